// Swept-stroke cuts (Owada et al. 2004 §4): the cut parameterization, per-pixel region labels
// by point-in-mesh tests, and the model split by the swept surface (CGAL PMP::clip).
#include "geom/cut.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <tuple>

#include <fmt/format.h>

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/clip.h>
#include <CGAL/Polygon_mesh_processing/triangulate_faces.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>

#include "core/error.h"

namespace retex::geom {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point3 = K::Point_3;
using SM = CGAL::Surface_mesh<Point3>;
using Primitive = CGAL::AABB_face_graph_triangle_primitive<SM>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
namespace PMP = CGAL::Polygon_mesh_processing;

constexpr double kPi = 3.14159265358979323846;

SM toSurfaceMesh(const io::Mesh& mesh, const cv::Vec3d& r = {1, 0, 0}, const cv::Vec3d& d = {0, 1, 0},
                 const cv::Vec3d& f = {0, 0, 1}) {
  SM sm;
  std::vector<SM::Vertex_index> vs;
  vs.reserve(mesh.tri.n_vertices());
  for (auto v : mesh.tri.vertices()) {
    const auto& p = mesh.tri.point(v);
    const cv::Vec3d q(p[0], p[1], p[2]);
    vs.push_back(sm.add_vertex(Point3(q.dot(r), q.dot(d), q.dot(f))));
  }
  for (auto fh : mesh.tri.faces()) {
    std::vector<SM::Vertex_index> c;
    for (auto v : mesh.tri.fv_range(fh)) c.push_back(vs[v.idx()]);
    if (c.size() == 3) sm.add_face(c[0], c[1], c[2]);
  }
  return sm;
}

double cross2(const cv::Vec2d& a, const cv::Vec2d& b) { return a[0] * b[1] - a[1] * b[0]; }

bool segmentsCross(const cv::Vec2d& a, const cv::Vec2d& b, const cv::Vec2d& c, const cv::Vec2d& d) {
  const double d1 = cross2(b - a, c - a), d2 = cross2(b - a, d - a), d3 = cross2(d - c, a - c), d4 = cross2(d - c, b - c);
  return ((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0));
}

}  // namespace

cv::Vec3d CutView::right() const {
  const double y = yaw_deg * kPi / 180;
  return {std::cos(y), 0, -std::sin(y)};
}
cv::Vec3d CutView::forward() const {
  // yaw 0, pitch 0: -Z. Yaw turns about +Y; pitch > 0 tilts the view direction down.
  const double y = yaw_deg * kPi / 180, p = pitch_deg * kPi / 180;
  return {-std::sin(y) * std::cos(p), -std::sin(p), -std::cos(y) * std::cos(p)};
}
cv::Vec3d CutView::down() const { return forward().cross(right()); }

void CutOptions::check() const {
  RETEX_CHECK_ARG(std::isfinite(pixel_size) && pixel_size >= 1.0 / 400 - 1e-12 && pixel_size <= 1.0 / 150 + 1e-12,
                  "pixel_size", "pixel_size must be in [1/400, 1/150] of the box, got {}", pixel_size);
  RETEX_CHECK_ARG(max_side >= 16 && max_side <= 16384, "max_side", "max_side must be in [16, 16384], got {}", max_side);
}

cv::Vec2d SweptCut::strokeAt(double a, cv::Vec2d* tangent) const {
  a = std::clamp(a, 0.0, arc.back());
  std::size_t i = std::size_t(std::upper_bound(arc.begin(), arc.end(), a) - arc.begin());
  i = std::clamp<std::size_t>(i, 1, stroke.size() - 1);
  const double len = arc[i] - arc[i - 1], s = len > 0 ? (a - arc[i - 1]) / len : 0;
  const cv::Vec2d d = stroke[i] - stroke[i - 1];
  if (tangent) *tangent = d / std::max(1e-300, cv::norm(d));
  return stroke[i - 1] + s * d;
}

cv::Vec3d SweptCut::point(double x, double y) const {
  const cv::Vec2d uv = strokeAt(y * pixel_size);
  const double t = depth_near + x * pixel_size;
  return uv[0] * view.right() + uv[1] * view.down() + t * view.forward();
}

SweptCut makeSweptCut(const std::vector<cv::Vec2d>& screen, const CutView& view, const CutOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(std::isfinite(view.yaw_deg) && std::isfinite(view.pitch_deg) && std::abs(view.pitch_deg) <= 90,
                    "view", "the view must be finite with pitch in [-90, 90], got {}, {}", view.yaw_deg, view.pitch_deg);
  SweptCut c;
  c.view = view;
  c.pixel_size = options.pixel_size;
  for (const cv::Vec2d& s : screen) {
    RETEX_CHECK_INPUT(std::isfinite(s[0]) && std::isfinite(s[1]) && s[0] >= -0.5 && s[0] <= 1.5 && s[1] >= -0.5 &&
                          s[1] <= 1.5,
                      "stroke", "stroke points must be finite screen coordinates in [-0.5, 1.5], got ({}, {})", s[0], s[1]);
    const cv::Vec2d uv((s[0] - 0.5) * kCutScreenSide, (s[1] - 0.5) * kCutScreenSide);
    if (!c.stroke.empty() && cv::norm(uv - c.stroke.back()) < 1e-9) continue;
    c.stroke.push_back(uv);
  }
  RETEX_CHECK_INPUT(c.stroke.size() >= 2, "stroke", "the stroke needs at least 2 distinct points, got {}", c.stroke.size());
  for (std::size_t i = 0; i + 1 < c.stroke.size(); ++i)
    for (std::size_t j = i + 2; j + 1 < c.stroke.size(); ++j)
      RETEX_CHECK_INPUT(!segmentsCross(c.stroke[i], c.stroke[i + 1], c.stroke[j], c.stroke[j + 1]), "stroke",
                        "the stroke crosses itself (segments {} and {})", i, j);
  c.arc.assign(1, 0.0);
  for (std::size_t i = 1; i < c.stroke.size(); ++i) c.arc.push_back(c.arc.back() + cv::norm(c.stroke[i] - c.stroke[i - 1]));
  const cv::Vec3d f = view.forward();
  c.depth_near = std::numeric_limits<double>::max();
  c.depth_far = -c.depth_near;
  for (int k = 0; k < 8; ++k) {
    const cv::Vec3d corner((k & 1) ? 0.5 : -0.5, (k & 2) ? 0.5 : -0.5, (k & 4) ? 0.5 : -0.5);
    c.depth_near = std::min(c.depth_near, corner.dot(f));
    c.depth_far = std::max(c.depth_far, corner.dot(f));
  }
  const double w = std::ceil((c.depth_far - c.depth_near) / c.pixel_size - 1e-9),
               h = std::ceil(c.arc.back() / c.pixel_size - 1e-9);
  RETEX_CHECK_INPUT(w <= options.max_side && h <= options.max_side, "pixel_size",
                    "the cross-section would be {}x{} pixels, above max_side {}", w, h, options.max_side);
  c.size = cv::Size(std::max(1, int(w)), std::max(1, int(h)));
  return c;
}

struct MeshInside::Impl {
  SM sm;
  Tree tree;
  std::unique_ptr<CGAL::Side_of_triangle_mesh<SM, K>> side;
};

MeshInside::MeshInside(const io::Mesh& mesh) : impl_(new Impl) {
  impl_->sm = toSurfaceMesh(mesh);
  impl_->tree.insert(faces(impl_->sm).first, faces(impl_->sm).second, impl_->sm);
  impl_->tree.build();
  impl_->side = std::make_unique<CGAL::Side_of_triangle_mesh<SM, K>>(impl_->sm);
}
MeshInside::~MeshInside() { delete impl_; }
MeshInside::MeshInside(MeshInside&& o) noexcept : impl_(o.impl_) { o.impl_ = nullptr; }
MeshInside& MeshInside::operator=(MeshInside&& o) noexcept {
  std::swap(impl_, o.impl_);
  return *this;
}

bool MeshInside::operator()(const cv::Vec3d& p) const {
  return (*impl_->side)(Point3(p[0], p[1], p[2])) != CGAL::ON_UNBOUNDED_SIDE;
}

std::vector<double> MeshInside::crossings(const cv::Vec3d& o, const cv::Vec3d& d) const {
  const K::Line_3 line(Point3(o[0], o[1], o[2]), K::Vector_3(d[0], d[1], d[2]));
  using Hit = Tree::Intersection_and_primitive_id<K::Line_3>::Type;
  std::vector<Hit> hits;
  impl_->tree.all_intersections(line, std::back_inserter(hits));
  std::vector<double> t;
  const double dd = d.dot(d);
  for (const Hit& h : hits) {
    if (const Point3* p = boost::get<Point3>(&h.first)) {
      t.push_back(((p->x() - o[0]) * d[0] + (p->y() - o[1]) * d[1] + (p->z() - o[2]) * d[2]) / dd);
    } else {
      t.push_back(std::numeric_limits<double>::quiet_NaN());  // coplanar: degenerate, caller falls back
    }
  }
  std::sort(t.begin(), t.end());
  std::vector<double> out;
  for (double v : t) {
    if (std::isnan(v)) return {std::numeric_limits<double>::quiet_NaN()};
    if (out.empty() || v - out.back() > 1e-9) out.push_back(v);
  }
  return out;
}

cv::Mat cutLabels(const SweptCut& cut, const std::vector<const MeshInside*>& meshes, const std::vector<int>& depth) {
  RETEX_CHECK_ARG(meshes.size() == depth.size(), "depth", "one depth per mesh: {} meshes, {} depths", meshes.size(),
                  depth.size());
  cv::Mat labels(cut.size, CV_32SC1, cv::Scalar(-1));
  cv::Mat best(cut.size, CV_32SC1, cv::Scalar(-1));
  const cv::Vec3d f = cut.view.forward();
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    for (int y = 0; y < cut.size.height; ++y) {
      const cv::Vec3d o = cut.point(0.0, y + 0.5);  // t = depth_near + 0 at x = 0
      const cv::Vec3d origin = o - cut.depth_near * f;     // the line's t is the absolute depth
      const std::vector<double> t = meshes[m]->crossings(origin, f);
      const bool parity_ok = !(t.size() == 1 && std::isnan(t[0])) && t.size() % 2 == 0;
      for (int x = 0; x < cut.size.width; ++x) {
        if (best.at<int>(y, x) >= depth[m]) continue;
        bool inside;
        if (parity_ok) {
          const double tx = cut.depth_near + (x + 0.5) * cut.pixel_size;
          const std::size_t below = std::size_t(std::lower_bound(t.begin(), t.end(), tx) - t.begin());
          inside = below % 2 == 1;
        } else {
          inside = (*meshes[m])(cut.point(x + 0.5, y + 0.5));
        }
        if (inside) {
          best.at<int>(y, x) = depth[m];
          labels.at<int>(y, x) = int(m);
        }
      }
    }
  }
  return labels;
}

io::Mesh splitByCut(const io::Mesh& mesh, const SweptCut& cut) {
  const cv::Vec3d r = cut.view.right(), d = cut.view.down(), f = cut.view.forward();
  // The mesh in view coordinates (u, v, t): a right-handed frame (r x d = f).
  SM tm = toSurfaceMesh(mesh, r, d, f);
  // The kept side: the region right of the reversed stroke, closed by a square of side 2B
  // around the view; the stroke's ends are extended along their tangents beyond the square.
  const double B = 3.0;
  std::vector<cv::Vec2d> s = cut.stroke;
  auto exitPoint = [&](const cv::Vec2d& p, const cv::Vec2d& dir) {  // from p inside, along dir, to the square
    double tmin = std::numeric_limits<double>::max();
    for (int a = 0; a < 2; ++a)
      if (std::abs(dir[a]) > 1e-12) tmin = std::min(tmin, ((dir[a] > 0 ? B : -B) - p[a]) / dir[a]);
    return p + tmin * dir;
  };
  cv::Vec2d t0 = s[0] - s[1], t1 = s.back() - s[s.size() - 2];
  t0 /= cv::norm(t0);
  t1 /= cv::norm(t1);
  const cv::Vec2d A = exitPoint(s.front(), t0), Bp = exitPoint(s.back(), t1);
  // Square boundary position as a perimeter parameter (counter-clockwise in (u, v)).
  auto perim = [&](const cv::Vec2d& p) {
    if (std::abs(p[1] + B) < 1e-9) return (p[0] + B);              // bottom edge v = -B, u increasing
    if (std::abs(p[0] - B) < 1e-9) return 2 * B + (p[1] + B);      // right edge
    if (std::abs(p[1] - B) < 1e-9) return 4 * B + (B - p[0]);      // top edge, u decreasing
    return 6 * B + (B - p[1]);                                     // left edge
  };
  const cv::Vec2d corners[4] = {{B, -B}, {B, B}, {-B, B}, {-B, -B}};
  const double cpar[4] = {2 * B, 4 * B, 6 * B, 8 * B};
  // Polygon: B' -> stroke reversed -> A, then counter-clockwise along the square from A to B'.
  std::vector<cv::Vec2d> poly;
  poly.push_back(Bp);
  for (auto it = s.rbegin(); it != s.rend(); ++it) poly.push_back(*it);
  poly.push_back(A);
  const double pa = perim(A), pb = perim(Bp);
  double span = pb - pa;
  if (span <= 0) span += 8 * B;
  const std::size_t first_corner = poly.size();
  for (int k = 0; k < 4; ++k) {
    double q = cpar[k] - pa;
    if (q <= 0) q += 8 * B;
    if (q < span) poly.push_back(corners[k]);
  }
  std::sort(poly.begin() + long(first_corner), poly.end(), [&](const cv::Vec2d& a, const cv::Vec2d& b) {
    double qa = perim(a) - pa, qb = perim(b) - pa;
    if (qa <= 0) qa += 8 * B;
    if (qb <= 0) qb += 8 * B;
    return qa < qb;
  });
  double area = 0;
  for (std::size_t i = 0; i < poly.size(); ++i) area += cross2(poly[i], poly[(i + 1) % poly.size()]);
  if (area < 0) std::reverse(poly.begin(), poly.end());
  // The prism over depth [-B, B].
  SM clipper;
  std::vector<SM::Vertex_index> lo, hi;
  for (const cv::Vec2d& p : poly) {
    lo.push_back(clipper.add_vertex(Point3(p[0], p[1], -B)));
    hi.push_back(clipper.add_vertex(Point3(p[0], p[1], B)));
  }
  const std::size_t n = poly.size();
  clipper.add_face(hi);
  std::vector<SM::Vertex_index> lo_rev(lo.rbegin(), lo.rend());
  clipper.add_face(lo_rev);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = (i + 1) % n;
    clipper.add_face(lo[i], lo[j], hi[j], hi[i]);
  }
  PMP::triangulate_faces(clipper);
  try {
    PMP::clip(tm, clipper, CGAL::parameters::clip_volume(true));
  } catch (const std::exception& e) {
    throw Error(fmt::format("CGAL could not clip the mesh with the cut: {}", e.what()));
  }
  RETEX_CHECK_INPUT(tm.number_of_faces() > 0, "stroke",
                    "nothing of the mesh is on the kept side of the cut (the stroke's left on screen)");
  // Back to io::Mesh: cap faces (every corner on the swept surface) get the cut's UVs.
  auto strokeDistance = [&](const cv::Vec2d& p, double* arc) {
    double best = std::numeric_limits<double>::max(), best_arc = 0;
    for (std::size_t i = 0; i + 1 < s.size(); ++i) {
      const cv::Vec2d a = s[i], e = s[i + 1] - s[i];
      const double len2 = e.dot(e), q = len2 > 0 ? std::clamp((p - a).dot(e) / len2, 0.0, 1.0) : 0.0;
      const double dist = cv::norm(p - (a + q * e));
      if (dist < best) {
        best = dist;
        best_arc = cut.arc[i] + q * std::sqrt(len2);
      }
    }
    for (const auto& [from, dir, at] : {std::tuple{s.front(), t0, 0.0}, std::tuple{s.back(), t1, cut.arc.back()}}) {
      const double q = std::max(0.0, (p - from).dot(dir));
      const double dist = cv::norm(p - (from + q * dir));
      if (dist < best) {
        best = dist;
        best_arc = at;
      }
    }
    *arc = best_arc;
    return best;
  };
  io::MeshData data;
  data.part_names = {"surface", "cut"};
  std::vector<int> vid(tm.number_of_vertices() + tm.number_of_removed_vertices(), -1);
  std::vector<double> varc(vid.size(), 0), vdist(vid.size(), 0), vdepth(vid.size(), 0);
  for (auto v : tm.vertices()) {
    const Point3& p = tm.point(v);
    vid[v.idx()] = int(data.positions.size());
    const cv::Vec3d q = p.x() * r + p.y() * d + p.z() * f;
    data.positions.push_back(OpenMesh::Vec3f(float(q[0]), float(q[1]), float(q[2])));
    vdist[v.idx()] = strokeDistance({p.x(), p.y()}, &varc[v.idx()]);
    vdepth[v.idx()] = p.z();
  }
  const double eps = 1e-6;
  data.uvs.push_back(OpenMesh::Vec2f(0, 0));
  const double W = cut.size.width * cut.pixel_size, H = cut.size.height * cut.pixel_size;
  for (auto fh : tm.faces()) {
    std::vector<int> vs, uvs;
    bool cap = true;
    for (auto v : CGAL::vertices_around_face(tm.halfedge(fh), tm)) {
      vs.push_back(vid[v.idx()]);
      cap = cap && vdist[v.idx()] < eps;
    }
    for (auto v : CGAL::vertices_around_face(tm.halfedge(fh), tm)) {
      if (!cap) {
        uvs.push_back(0);
        continue;
      }
      uvs.push_back(int(data.uvs.size()));
      data.uvs.push_back(OpenMesh::Vec2f(float((vdepth[v.idx()] - cut.depth_near) / W), float(1.0 - varc[v.idx()] / H)));
    }
    data.addFace(vs, cap ? 1 : 0, uvs);
  }
  io::MeshBuildOptions bo;
  return io::buildMesh(data, bo, "cut mesh");
}

}  // namespace retex::geom
