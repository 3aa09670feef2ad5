#include "geom/raster.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "geom/raster_detail.h"

namespace retex::geom {

void RasterOptions::check() const {
  RETEX_CHECK_ARG(near_plane > 0 && std::isfinite(near_plane), "near_plane",
                  "raster near_plane must be positive and finite, got {}", near_plane);
}

namespace detail {
void checkRasterInputs(const Camera& camera, const RasterOptions& options) {
  options.check();
  camera.check();
  RETEX_CHECK_INPUT(camera.width <= 65536 && camera.height <= 65536, "camera",
                    "raster size {}x{} is too large (at most 65536 per side)", camera.width, camera.height);
}
bool hasInt64Atomics(cl::Context& ctx) {
  const std::string ext = ctx.device().getInfo<CL_DEVICE_EXTENSIONS>();
  return ext.find("cl_khr_int64_base_atomics") != std::string::npos &&
         ext.find("cl_khr_int64_extended_atomics") != std::string::npos;
}
}  // namespace detail

std::vector<float> creaseCornerNormals(const io::Mesh& mesh, double crease_deg) {
  const std::vector<OpenMesh::Vec3f> n = io::creaseNormals(mesh, crease_deg);
  std::vector<float> out;
  out.reserve(9 * mesh.faceCount());
  for (auto f : mesh.tri.faces())
    for (auto h : mesh.tri.fh_range(f))
      for (int j = 0; j < 3; ++j) out.push_back(n[size_t(h.idx())][j]);
  return out;
}

MeshCorners flattenCorners(const io::Mesh& mesh, double crease_deg) {
  RETEX_CHECK_INPUT(mesh.faceCount() > 0, "mesh", "mesh has no faces");
  RETEX_CHECK_INPUT(mesh.faceCount() < size_t(1) << 31, "mesh", "mesh has too many faces ({})", mesh.faceCount());
  const auto& tri = mesh.tri;
  MeshCorners c;
  const size_t n = mesh.faceCount();
  c.positions.reserve(9 * n);
  c.normals.reserve(9 * n);
  c.uvs.reserve(6 * n);
  c.parts.reserve(n);
  c.has_uvs = mesh.has_uvs;
  RETEX_CHECK_ARG(crease_deg == kMeshNormals || crease_deg == kVertexNormals || (std::isfinite(crease_deg) && crease_deg >= 0),
                  "crease_angle", "crease angle must be >= 0 degrees, got {}", crease_deg);
  // Split again only where it changes something: no file normals and another crease.
  std::vector<OpenMesh::Vec3f> split;
  if (crease_deg >= 0 && !mesh.has_normals && crease_deg != mesh.crease_angle_deg)
    split = io::creaseNormals(mesh, crease_deg);
  for (auto f : tri.faces()) {
    auto h = tri.halfedge_handle(f);
    for (int i = 0; i < 3; ++i) {
      const auto v = tri.to_vertex_handle(h);
      const auto& p = tri.point(v);
      const auto& nv = crease_deg == kVertexNormals ? tri.normal(v)
                       : !split.empty()            ? split[size_t(h.idx())]
                                                   : tri.normal(h);
      for (int j = 0; j < 3; ++j) {
        c.positions.push_back(p[j]);
        c.normals.push_back(nv[j]);
      }
      const auto uv = mesh.has_uvs ? tri.texcoord2D(h) : io::TriMesh::TexCoord2D(0, 0);
      c.uvs.push_back(uv[0]);
      c.uvs.push_back(uv[1]);
      h = tri.next_halfedge_handle(h);
    }
    c.parts.push_back(mesh.partOf(f));
  }
  return c;
}

DeviceMesh DeviceMesh::upload(cl::Context& ctx, const MeshCorners& c) {
  RETEX_CHECK_INPUT(c.faces() > 0, "mesh", "mesh has no faces");
  DeviceMesh d;
  d.faces = static_cast<int>(c.faces());
  d.has_uvs = c.has_uvs;
  auto up = [&ctx](const auto& v) {
    cl::Buffer b(ctx, v.size() * sizeof(v[0]), CL_MEM_READ_ONLY);
    b.write(v.data(), b.bytes());
    return b;
  };
  d.positions = up(c.positions);
  d.normals = up(c.normals);
  d.uvs = up(c.uvs);
  d.parts = up(c.parts);
  return d;
}

DeviceMesh DeviceMesh::upload(cl::Context& ctx, const io::Mesh& mesh, double crease_deg) {
  return upload(ctx, flattenCorners(mesh, crease_deg));
}

size_t RasterMaps::coveredPixels() const { return face.empty() ? 0 : size_t(cv::countNonZero(face >= 0)); }

namespace {
cv::Mat downloadInts(const cl::Buffer& b, int w, int h) {
  cv::Mat m(h, w, CV_32SC1);
  b.read(m.ptr(), m.total() * sizeof(int));
  return m;
}
}  // namespace

RasterMaps DeviceRaster::download() const {
  RasterMaps m;
  m.depth = depth.download();
  m.face = downloadInts(face, width, height);
  m.part = downloadInts(part, width, height);
  if (!bary.empty()) {
    m.bary = bary.download();
    m.normal = normal.download();
    m.face_normal = face_normal.download();
    if (has_uvs) m.uv = uv.download();
  }
  return m;
}

DeviceRaster rasterize(const DeviceMesh& mesh, const Camera& camera, const RasterOptions& options) {
  detail::checkRasterInputs(camera, options);
  cl::Context& ctx = mesh.context();
  const int w = camera.width, h = camera.height;
  const size_t npix = size_t(w) * h;
  const detail::CameraF cf = detail::cameraF(camera);
  const cl_float4 r0{{cf.r[0][0], cf.r[0][1], cf.r[0][2], cf.r[0][3]}};
  const cl_float4 r1{{cf.r[1][0], cf.r[1][1], cf.r[1][2], cf.r[1][3]}};
  const cl_float4 r2{{cf.r[2][0], cf.r[2][1], cf.r[2][2], cf.r[2][3]}};
  const cl_float4 k{{cf.k[0], cf.k[1], cf.k[2], cf.k[3]}};
  const bool int64 = options.int64_atomics && detail::hasInt64Atomics(ctx);
  const cl::Defines defs{{"ORTHO", camera.orthographic ? "1" : "0"}, {"RT_INT64", int64 ? "1" : "0"}};

  DeviceRaster out;
  out.width = w;
  out.height = h;
  out.has_uvs = mesh.has_uvs;
  cl::Buffer zkey(ctx, npix * sizeof(cl_uint));
  out.face = cl::Buffer(ctx, npix * sizeof(cl_int));
  out.part = cl::Buffer(ctx, npix * sizeof(cl_int));
  out.depth = cl::DeviceImage(ctx, w, h, 1);

  const size_t nf = size_t(mesh.faces);
  if (int64) {
    cl::Buffer zf(ctx, npix * sizeof(cl_ulong));
    auto clear = ctx.kernel("geom/raster", "raster_clear64", defs);
    ctx.run(clear, {npix, 1}, zf, static_cast<cl_int>(npix));
    auto kdf = ctx.kernel("geom/raster", "raster_depth_face", defs);
    ctx.run(kdf, {nf, 1}, mesh.positions, mesh.faces, r0, r1, r2, k, cf.skew, options.near_plane, w, h, zf);
    auto split = ctx.kernel("geom/raster", "raster_split64", defs);
    ctx.run(split, {npix, 1}, zf, static_cast<cl_int>(npix), zkey, out.face);
  } else {
    auto clear = ctx.kernel("geom/raster", "raster_clear", defs);
    ctx.run(clear, {npix, 1}, zkey, out.face, static_cast<cl_int>(npix));
    auto kd = ctx.kernel("geom/raster", "raster_depth", defs);
    ctx.run(kd, {nf, 1}, mesh.positions, mesh.faces, r0, r1, r2, k, cf.skew, options.near_plane, w, h, zkey);
    auto kf = ctx.kernel("geom/raster", "raster_face", defs);
    ctx.run(kf, {nf, 1}, mesh.positions, mesh.faces, r0, r1, r2, k, cf.skew, options.near_plane, w, h, zkey,
            out.face);
  }
  const cl::Range image{size_t(w), size_t(h)};
  if (!options.attributes) {
    auto kr = ctx.kernel("geom/raster", "raster_resolve_depth", defs);
    ctx.run(kr, image, mesh.parts, w, h, zkey, out.face, out.depth, out.part);
    return out;
  }
  out.bary = cl::DeviceImage(ctx, w, h, 2);
  out.normal = cl::DeviceImage(ctx, w, h, 3);
  out.face_normal = cl::DeviceImage(ctx, w, h, 3);
  out.uv = cl::DeviceImage(ctx, w, h, 2);
  auto kr = ctx.kernel("geom/raster", "raster_resolve", defs);
  ctx.run(kr, image, mesh.positions, mesh.normals, mesh.uvs, mesh.parts, r0, r1, r2, k, cf.skew, w, h, zkey, out.face,
          out.depth, out.part, out.bary, out.normal, out.face_normal, out.uv);
  return out;
}

RasterMaps rasterize(cl::Context& ctx, const io::Mesh& mesh, const Camera& camera, const RasterOptions& options) {
  return rasterize(DeviceMesh::upload(ctx, mesh), camera, options).download();
}

}  // namespace retex::geom
