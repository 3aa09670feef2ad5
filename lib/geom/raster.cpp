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
  RETEX_CHECK_ARG(std::isfinite(crease_deg) && crease_deg >= 0, "crease_angle", "crease angle must be >= 0 degrees, got {}",
                  crease_deg);
  const auto& tri = mesh.tri;
  using FH = io::TriMesh::FaceHandle;
  using HH = io::TriMesh::HalfedgeHandle;
  auto faceNormal = [&](FH f) {
    const OpenMesh::Vec3f n = tri.normal(f);
    return cv::Vec3d(n[0], n[1], n[2]);
  };
  const double cos_crease = std::cos(std::min(crease_deg, 180.0) * CV_PI / 180.0);
  // An edge is sharp when it is a boundary or its faces' normals differ by more than the crease.
  auto sharp = [&](HH h) {
    const HH o = tri.opposite_halfedge_handle(h);
    if (tri.is_boundary(h) || tri.is_boundary(o)) return true;
    if (crease_deg >= 180) return false;
    return faceNormal(tri.face_handle(h)).dot(faceNormal(tri.face_handle(o))) < cos_crease;
  };
  // Corner angle at the vertex h points to, in h's face.
  auto cornerAngle = [&](HH h) {
    const auto p = tri.point(tri.to_vertex_handle(h));
    const auto a = tri.point(tri.from_vertex_handle(h)) - p;
    const auto b = tri.point(tri.to_vertex_handle(tri.next_halfedge_handle(h))) - p;
    const double la = a.norm(), lb = b.norm();
    if (!(la > 0 && lb > 0)) return 0.0;
    return std::acos(std::clamp(double(a.dot(b)) / (la * lb), -1.0, 1.0));
  };
  std::vector<float> out;
  out.reserve(9 * mesh.faceCount());
  for (auto f : tri.faces()) {
    HH h = tri.halfedge_handle(f);
    for (int i = 0; i < 3; ++i, h = tri.next_halfedge_handle(h)) {
      // h points into the corner's vertex v. Walk the fan both ways from f: across
      // next(h) (the edge leaving v in f) and across h itself, stopping at sharp edges.
      cv::Vec3d sum = cornerAngle(h) * faceNormal(f);
      const size_t valence_guard = 4096;
      HH a = h;
      bool closed = false;
      for (size_t k = 0; k < valence_guard; ++k) {
        const HH e = tri.next_halfedge_handle(a);
        if (sharp(e)) break;
        a = tri.opposite_halfedge_handle(e);  // into v, in the next face
        if (a == h) {
          closed = true;  // the whole fan is one smooth wedge
          break;
        }
        sum += cornerAngle(a) * faceNormal(tri.face_handle(a));
      }
      if (!closed) {
        HH b = h;
        for (size_t k = 0; k < valence_guard; ++k) {
          if (sharp(b)) break;
          b = tri.prev_halfedge_handle(tri.opposite_halfedge_handle(b));  // into v, in the previous face
          if (b == h || b == a) break;
          sum += cornerAngle(b) * faceNormal(tri.face_handle(b));
        }
      }
      const double len = cv::norm(sum);
      const cv::Vec3d n = len > 0 && std::isfinite(len) ? sum / len : faceNormal(f);
      for (int j = 0; j < 3; ++j) out.push_back(float(n[j]));
    }
  }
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
  for (auto f : tri.faces()) {
    auto h = tri.halfedge_handle(f);
    for (int i = 0; i < 3; ++i) {
      const auto v = tri.to_vertex_handle(h);
      const auto& p = tri.point(v);
      const auto& nv = tri.normal(v);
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
  if (crease_deg >= 0 && !mesh.has_normals) c.normals = creaseCornerNormals(mesh, crease_deg);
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
