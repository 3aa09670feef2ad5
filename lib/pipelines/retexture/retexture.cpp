#include "pipelines/retexture/retexture.h"

#include <chrono>
#include <cmath>
#include <map>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::retexture {

void RetextureOptions::check() const {
  mesh.check();
  shading.check();
  parameterize.check();
  poisson.check();
  RETEX_CHECK_ARG(texture_scale > 0 && texture_scale <= 1000, "texture_scale", "texture scale must be in (0, 1000], got {}",
                  texture_scale);
  RETEX_CHECK_ARG(luminance_mix >= 0 && luminance_mix <= 1, "luminance_mix", "luminance mix must be in [0, 1], got {}",
                  luminance_mix);
  if (quad) {
    quad->check();
    RETEX_CHECK_ARG(parameterize.occlusions.empty(), "quad", "a planar quad and self-occlusions exclude each other");
  }
}

namespace {
struct Clock {
  std::chrono::steady_clock::time_point t = std::chrono::steady_clock::now();
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - t).count();
    t = now;
    return ms;
  }
};
// The ROI less, for every pair of 4-neighbour pixels whose centres lie on the two sides of an
// occlusion polyline segment a -> b, the one where (b - a) x (p - a) < 0, and less the pixels
// of duplicated mesh vertices (two coordinates at one pixel): no 4-neighbour coupling of the
// Poisson problem crosses a cut, and every pixel left keeps the side its centre is on.
cv::Mat cutRoi(const cv::Mat& roi, const ParameterizeOptions& options, const RoiMesh& mesh) {
  cv::Mat out = roi.clone();
  auto cross = [](const cv::Point2d& u, const cv::Point2d& v) { return u.x * v.y - u.y * v.x; };
  for (const auto& o : options.occlusions)
    for (size_t i = 0; i + 1 < o.polyline.size(); ++i) {
      const cv::Point2d a = o.polyline[i], b = o.polyline[i + 1], d = b - a;
      if (d.dot(d) == 0) continue;
      const int x0 = std::max(0, int(std::floor(std::min(a.x, b.x))) - 1);
      const int x1 = std::min(roi.cols - 1, int(std::ceil(std::max(a.x, b.x))) + 1);
      const int y0 = std::max(0, int(std::floor(std::min(a.y, b.y))) - 1);
      const int y1 = std::min(roi.rows - 1, int(std::ceil(std::max(a.y, b.y))) + 1);
      auto left = [&](const cv::Point2d& p) { return cross(d, p - a) >= 0; };
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x)
          for (const cv::Point q : {cv::Point(x + 1, y), cv::Point(x, y + 1)}) {
            if (q.x >= roi.cols || q.y >= roi.rows) continue;
            const cv::Point2d pp(x, y), qq(q.x, q.y);
            const bool lp = left(pp), lq = left(qq);
            if (lp == lq) continue;
            // Where the pixel step meets the segment's line: within the segment?
            const double cp = cross(d, pp - a), cq = cross(d, qq - a);
            const cv::Point2d hit = pp + (qq - pp) * (cp / (cp - cq));
            const double t = (hit - a).dot(d) / d.dot(d);
            if (t < 0 || t > 1) continue;
            const cv::Point r = lp ? q : cv::Point(x, y);
            out.at<unsigned char>(r) = 0;
          }
    }
  std::map<std::pair<long, long>, int> at;
  for (const auto& v : mesh.vertices) ++at[{std::lround(v.x), std::lround(v.y)}];
  for (const auto& [p, count] : at)
    if (count > 1 && p.first >= 0 && p.second >= 0 && p.first < roi.cols && p.second < roi.rows)
      out.at<unsigned char>(int(p.second), int(p.first)) = 0;
  return out;
}

// computeUvField on a plane (options.quad): every stage after the mesh is the homography.
template <typename StageDone>
UvFieldResult planeUvField(const cv::Mat& image, const cv::Mat& roi, const cv::Mat& normals, const RoiMesh& mesh,
                           const RetextureOptions& options, UvFieldResult& r, Clock& clock, StageDone&& stageDone) {
  r.plane = planeFromQuad(*options.quad, image.size(), "quad");
  const PlaneMapping& plane = *r.plane;
  if (normals.empty()) {
    r.normals = cv::Mat(image.size(), CV_32FC3, cv::Scalar(0, 0, -1));
    r.normals.setTo(cv::Scalar(plane.normal[0], plane.normal[1], plane.normal[2]), roi);
  } else {
    RETEX_CHECK(normals.type() == CV_32FC3 && normals.size() == image.size(),
                "computeUvField: normals must be CV_32FC3 of the image size");
    r.normals = normals.clone();
  }
  r.timings_ms["normals"] = clock.lap();
  stageDone();
  r.mesh = mesh;
  r.mesh_uv.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) r.mesh_uv.push_back(planeUv(plane, v));
  // The homography keeps or mirrors every triangle's orientation alike (a clockwise quad on
  // screen keeps it); a triangle against that is flipped (none, unless a node is past the horizon).
  const auto& q = options.quad->corners;
  const double orientation =
      signedArea(planeUv(plane, q[0]), planeUv(plane, q[1]), planeUv(plane, q[2])) * signedArea(q[0], q[1], q[2]) >= 0 ? 1.0 : -1.0;
  for (const auto& t : mesh.triangles) {
    const cv::Point2d &a = r.mesh_uv[size_t(t[0])], &b = r.mesh_uv[size_t(t[1])], &c = r.mesh_uv[size_t(t[2])];
    const double image_area = signedArea(mesh.vertices[size_t(t[0])], mesh.vertices[size_t(t[1])], mesh.vertices[size_t(t[2])]);
    const double uv_area = signedArea(a, b, c);
    if (!(uv_area * image_area * orientation > 0)) ++r.parameterize.flipped;
  }
  r.timings_ms["parameterize"] = clock.lap();
  stageDone();
  r.field = planeField(plane, roi);
  r.poisson.solver = "homography";
  r.timings_ms["homography"] = clock.lap();
  for (int s = 3; s < uvFieldStages(options.refine); ++s) stageDone();
  r.coverage = fieldCoverage(r.field, roi);
  return r;
}

// computeUvField after the mesh stage (normals, parameterization, Poisson or interpolation).
template <typename StageDone>
UvFieldResult fieldOnMesh(cl::Context& ctx, const cv::Mat& image, const cv::Mat& roi, const cv::Mat& normals,
                          const RoiMesh& mesh, const RetextureOptions& options, UvFieldResult& r, Clock& clock,
                          StageDone&& stageDone, bool snap_nodes = false);

}  // namespace

UvFieldResult computeUvField(cl::Context& ctx, const cv::Mat& image, const cv::Mat& roi, const cv::Mat& normals,
                             const RetextureOptions& options, const std::string& roi_subject) {
  options.check();
  RETEX_CHECK(image.type() == CV_32FC3, "computeUvField: image must be CV_32FC3");
  RETEX_CHECK(roi.type() == CV_8UC1 && roi.size() == image.size(), "computeUvField: roi must be CV_8UC1 of the image size");
  UvFieldResult r;
  Clock clock;
  auto stageDone = [&] {
    if (options.on_stage) options.on_stage();
  };
  MeshOptions mesh_options = options.mesh;
  for (const auto& o : options.parameterize.occlusions) mesh_options.cut_polylines.push_back(o.polyline);
  const RoiMesh mesh = buildMesh(image, roi, roi_subject, mesh_options);
  r.timings_ms["mesh"] = clock.lap();
  stageDone();
  if (options.quad) return planeUvField(image, roi, normals, mesh, options, r, clock, stageDone);
  return fieldOnMesh(ctx, image, roi, normals, mesh, options, r, clock, stageDone);
}

UvFieldResult computeUvFieldOnMesh(cl::Context& ctx, const cv::Mat& image, const cv::Mat& roi, const cv::Mat& normals,
                                   const RoiMesh& mesh, const RetextureOptions& options) {
  options.check();
  RETEX_CHECK_ARG(!options.quad, "quad", "computeUvFieldOnMesh takes no planar quad (it builds its own mesh)");
  RETEX_CHECK_ARG(options.parameterize.occlusions.empty(), "parameterize.occlusions",
                  "computeUvFieldOnMesh takes no occlusions (they cut the mesh stage's mesh)");
  RETEX_CHECK(image.type() == CV_32FC3, "computeUvFieldOnMesh: image must be CV_32FC3");
  RETEX_CHECK(roi.type() == CV_8UC1 && roi.size() == image.size(), "computeUvFieldOnMesh: roi must be CV_8UC1 of the image size");
  RETEX_CHECK(!mesh.triangles.empty(), "computeUvFieldOnMesh: the mesh has no triangle");
  for (size_t t = 0; t < mesh.triangles.size(); ++t)
    RETEX_CHECK(mesh.signedArea(int(t)) > 0, "computeUvFieldOnMesh: triangle {} is flipped or degenerate", t);
  UvFieldResult r;
  Clock clock;
  auto stageDone = [&] {
    if (options.on_stage) options.on_stage();
  };
  return fieldOnMesh(ctx, image, roi, normals, mesh, options, r, clock, stageDone, true);
}

namespace {
template <typename StageDone>
UvFieldResult fieldOnMesh(cl::Context& ctx, const cv::Mat& image, const cv::Mat& roi, const cv::Mat& normals,
                          const RoiMesh& mesh, const RetextureOptions& options, UvFieldResult& r, Clock& clock,
                          StageDone&& stageDone, bool snap_nodes) {
  if (normals.empty()) {
    cv::Vec3d light;
    r.normals = shapeFromShading(image, roi, options.shading, &light);
    r.light = light;
  } else {
    RETEX_CHECK(normals.type() == CV_32FC3 && normals.size() == image.size(),
                "computeUvField: normals must be CV_32FC3 of the image size");
    r.normals = normals.clone();
  }
  r.timings_ms["normals"] = clock.lap();
  stageDone();
  const std::vector<double> lengths = edgeLengths(mesh, r.normals, options.parameterize);
  OcclusionCut cut = cutOcclusions(mesh, lengths, options.parameterize);
  r.cut_edges = cut.cut_edges;
  r.virtual_points = cut.virtual_points;
  r.occlusion_points = cut.occlusion_points;
  r.mesh = std::move(cut.mesh);
  r.mesh_uv = parameterize(r.mesh, cut.lengths, options.parameterize, &r.parameterize, cut.virtual_edges);
  r.timings_ms["parameterize"] = clock.lap();
  stageDone();
  if (options.refine) {
    const cv::Mat offsets = textureOffsets(r.normals, options.parameterize.max_slant_deg);
    const cv::Mat domain = options.parameterize.occlusions.empty() ? roi : cutRoi(roi, options.parameterize, r.mesh);
    // Dirichlet values sit at pixels: a mesh with vertices between pixel centres (a tracked
    // copy) gives each vertex's nearest pixel the mesh interpolation there, not its own value.
    RoiMesh nodes;
    std::vector<cv::Point2d> node_uv;
    if (snap_nodes) {
      const cv::Mat interp = interpolateMesh(r.mesh, r.mesh_uv, image.size());
      nodes = r.mesh;
      node_uv = r.mesh_uv;
      for (size_t i = 0; i < nodes.vertices.size(); ++i) {
        const cv::Point2d q(std::round(nodes.vertices[i].x), std::round(nodes.vertices[i].y));
        if (q.x < 0 || q.y < 0 || q.x >= image.cols || q.y >= image.rows) continue;
        const cv::Vec2f f = interp.at<cv::Vec2f>(int(q.y), int(q.x));
        if (!std::isfinite(f[0]) || !std::isfinite(f[1])) continue;
        nodes.vertices[i] = q;
        node_uv[i] = cv::Point2d(f[0], f[1]);
      }
    }
    const UvProblem problem = snap_nodes ? buildUvProblem(domain, offsets, nodes, node_uv)
                                         : buildUvProblem(domain, offsets, r.mesh, r.mesh_uv);
    r.timings_ms["poisson_setup"] = clock.lap();
    stageDone();
    r.field = solveUv(ctx, problem, options.poisson, &r.poisson);
    if (!options.parameterize.occlusions.empty()) {  // the cut pixels: the mesh interpolation
      const cv::Mat interp = interpolateMesh(r.mesh, r.mesh_uv, image.size());
      interp.copyTo(r.field, roi & ~domain);
    }
    r.timings_ms["poisson_solve"] = clock.lap();
    stageDone();
  } else {
    r.field = interpolateMesh(r.mesh, r.mesh_uv, image.size());
    r.poisson.solver = "none";
    r.timings_ms["interpolate"] = clock.lap();
    stageDone();
  }
  r.coverage = fieldCoverage(r.field, roi);
  return r;
}
}  // namespace

cv::Mat applyTexture(cl::Context& ctx, const cv::Mat& image, const cv::Mat& field, const cv::Mat& texture,
                     const RetextureOptions& options) {
  options.check();
  RETEX_CHECK(field.size() == image.size(), "applyTexture: field and image differ in size");
  cv::Mat valid;
  const cv::Mat textured = sampleTexture(texture, field, options.texture_scale, &valid);
  return transferLighting(ctx, image, textured, valid, options.luminance_mix);
}

}  // namespace retex::retexture
