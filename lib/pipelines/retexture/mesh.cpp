#include "pipelines/retexture/mesh.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <set>

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::retexture {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
struct FaceInfo {
  int nesting = -1;  // number of constraint crossings from the infinite face
};
using Vb = CGAL::Triangulation_vertex_base_2<K>;
using Fbb = CGAL::Triangulation_face_base_with_info_2<FaceInfo, K>;
using Fb = CGAL::Constrained_triangulation_face_base_2<K, Fbb>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
// Exact_predicates_tag: contours that touch themselves (one-pixel necks) may make
// constraints intersect; CGAL then splits them instead of refusing.
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::Exact_predicates_tag>;

// CGAL's "mark domains": breadth-first from the infinite face, the nesting level grows by
// one each time a constrained edge is crossed; odd levels are inside the contours.
// `bounds(f, i)`: whether constrained edge i of f counts (cut polylines do not bound the ROI).
template <typename Bounds>
void markDomains(Cdt& cdt, Bounds&& bounds) {
  for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) f->info().nesting = -1;
  std::deque<Cdt::Face_handle> border{cdt.infinite_face()};
  int level = 0;
  while (!border.empty()) {
    std::deque<Cdt::Face_handle> next;
    while (!border.empty()) {
      std::deque<Cdt::Face_handle> queue{border.front()};
      border.pop_front();
      while (!queue.empty()) {
        Cdt::Face_handle f = queue.front();
        queue.pop_front();
        if (f->info().nesting != -1) continue;
        f->info().nesting = level;
        for (int i = 0; i < 3; ++i) {
          Cdt::Face_handle n = f->neighbor(i);
          if (n->info().nesting != -1) continue;
          if (cdt.is_constrained({f, i}) && bounds(f, i))
            next.push_back(n);
          else
            queue.push_back(n);
        }
      }
    }
    border = std::move(next);
    ++level;
  }
}

bool inRoi(const cv::Mat& roi, double x, double y) {
  const int ix = int(std::lround(x)), iy = int(std::lround(y));
  return ix >= 0 && iy >= 0 && ix < roi.cols && iy < roi.rows && roi.at<unsigned char>(iy, ix) != 0;
}

}  // namespace

double distanceToPolyline(const cv::Point2d& p, const std::vector<cv::Point2d>& polyline) {
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i + 1 < polyline.size(); ++i) {
    const cv::Point2d a = polyline[i], d = polyline[i + 1] - a;
    const double dd = d.dot(d);
    const double t = dd > 0 ? std::clamp((p - a).dot(d) / dd, 0.0, 1.0) : 0.0;
    best = std::min(best, cv::norm(p - (a + t * d)));
  }
  if (polyline.size() == 1) best = cv::norm(p - polyline[0]);
  return best;
}

bool segmentOnPolyline(const cv::Point2d& a, const cv::Point2d& b, const std::vector<cv::Point2d>& polyline,
                       double tolerance) {
  for (double t : {0.0, 0.25, 0.5, 0.75, 1.0})
    if (distanceToPolyline(a + t * (b - a), polyline) > tolerance) return false;
  return true;
}

void MeshOptions::check() const {
  RETEX_CHECK_ARG(max_spacing >= 2 && max_spacing <= 1000, "max_spacing", "max_spacing must be 2..1000, got {}",
                  max_spacing);
  RETEX_CHECK_ARG(feature_spacing >= 1 && feature_spacing <= max_spacing, "feature_spacing",
                  "feature_spacing must be 1..max_spacing, got {}", feature_spacing);
  RETEX_CHECK_ARG(canny_low >= 0 && canny_high >= canny_low && canny_high <= 1000, "canny_high",
                  "Canny thresholds must satisfy 0 <= low <= high <= 1000, got {} / {}", canny_low, canny_high);
  RETEX_CHECK_ARG(boundary_epsilon >= 0 && boundary_epsilon <= max_spacing, "boundary_epsilon",
                  "boundary_epsilon must be 0..max_spacing, got {}", boundary_epsilon);
  for (const auto& p : seed_points)
    RETEX_CHECK_ARG(std::isfinite(p.x) && std::isfinite(p.y) && std::abs(p.x) < 1e6 && std::abs(p.y) < 1e6,
                    "seed_points", "seed points must be finite pixel positions, got ({}, {})", p.x, p.y);
  for (const auto& line : cut_polylines) {
    RETEX_CHECK_ARG(line.size() >= 2, "cut_polylines", "a cut polyline needs at least 2 points, got {}", line.size());
    double length = 0;
    for (size_t i = 0; i < line.size(); ++i) {
      RETEX_CHECK_ARG(std::isfinite(line[i].x) && std::isfinite(line[i].y) && std::abs(line[i].x) < 1e6 &&
                          std::abs(line[i].y) < 1e6,
                      "cut_polylines", "cut polyline points must be finite pixel positions");
      if (i) length += cv::norm(line[i] - line[i - 1]);
    }
    RETEX_CHECK_ARG(length > 0, "cut_polylines", "a cut polyline must have a non-zero length");
  }
}

double RoiMesh::signedArea(int t) const {
  const cv::Vec3i& f = triangles[size_t(t)];
  return retexture::signedArea(vertices[size_t(f[0])], vertices[size_t(f[1])], vertices[size_t(f[2])]);
}

RoiMesh buildMesh(const cv::Mat& image, const cv::Mat& roi, const std::string& subject, const MeshOptions& options) {
  options.check();
  RETEX_CHECK(roi.type() == CV_8UC1 && roi.size() == image.size(), "buildMesh: roi must be CV_8UC1 of the image size");

  // 1. ROI contours (outer boundaries and holes), simplified, then split so no segment
  //    is longer than max_spacing. Points stay on integer pixel centres.
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(roi.clone(), contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
  std::vector<std::vector<cv::Point>> polygons;
  for (const auto& c : contours) {
    if (c.size() < 3) continue;
    std::vector<cv::Point> simple;
    if (options.boundary_epsilon > 0)
      cv::approxPolyDP(c, simple, options.boundary_epsilon, true);
    else
      simple = c;
    if (simple.size() < 3) continue;
    std::vector<cv::Point> dense;
    for (size_t i = 0; i < simple.size(); ++i) {
      const cv::Point a = simple[i], b = simple[(i + 1) % simple.size()];
      const double len = std::hypot(double(b.x - a.x), double(b.y - a.y));
      const int pieces = std::max(1, int(std::ceil(len / options.max_spacing)));
      for (int k = 0; k < pieces; ++k) {
        const double t = double(k) / pieces;
        const cv::Point p(int(std::lround(a.x + t * (b.x - a.x))), int(std::lround(a.y + t * (b.y - a.y))));
        if (dense.empty() || dense.back() != p) dense.push_back(p);
      }
    }
    while (dense.size() > 1 && dense.front() == dense.back()) dense.pop_back();
    if (dense.size() >= 3) polygons.push_back(std::move(dense));
  }

  // 2. Canny feature points strictly inside the ROI, thinned to feature_spacing.
  cv::Mat taken(roi.size(), CV_8UC1, cv::Scalar(0));  // pixels already holding a point
  std::vector<cv::Point> boundary_points, feature_points, fill_points;
  for (const auto& poly : polygons)
    for (const auto& p : poly) {
      boundary_points.push_back(p);
      taken.at<unsigned char>(p) = 255;
    }
  // Cut polylines: their pixels hold points too (no feature or grid point right next to them).
  cv::Mat cut_pixels(roi.size(), CV_8UC1, cv::Scalar(0));
  for (const auto& line : options.cut_polylines)
    for (size_t i = 0; i + 1 < line.size(); ++i)
      cv::line(cut_pixels, cv::Point(int(std::lround(line[i].x)), int(std::lround(line[i].y))),
               cv::Point(int(std::lround(line[i + 1].x)), int(std::lround(line[i + 1].y))), cv::Scalar(255), 1,
               cv::LINE_8);
  taken |= cut_pixels;
  cv::Mat cut_distance;  // distance to the nearest cut pixel (large without cuts)
  cv::distanceTransform(~cut_pixels, cut_distance, cv::DIST_L2, 5);
  cv::Mat interior;
  cv::erode(roi, interior, cv::Mat(), cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  // Seed points inside the ROI: kept exactly; no feature or grid point next to them.
  std::vector<int> seed_kept;  // indices into options.seed_points
  cv::Mat seed_pixels(roi.size(), CV_8UC1, cv::Scalar(0));
  for (size_t i = 0; i < options.seed_points.size(); ++i) {
    const cv::Point2d& p = options.seed_points[i];
    const int ix = int(std::lround(p.x)), iy = int(std::lround(p.y));
    if (ix < 0 || iy < 0 || ix >= roi.cols || iy >= roi.rows || !interior.at<unsigned char>(iy, ix)) continue;
    seed_kept.push_back(int(i));
    seed_pixels.at<unsigned char>(iy, ix) = 255;
  }
  taken |= seed_pixels;
  cv::Mat seed_distance;  // distance to the nearest seed pixel (large without seeds)
  cv::distanceTransform(~seed_pixels, seed_distance, cv::DIST_L2, 5);
  if (options.features) {
    cv::Mat gray = image;
    if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_RGB2GRAY);
    if (image.channels() == 4) cv::cvtColor(image, gray, cv::COLOR_RGBA2GRAY);
    cv::Mat gray8, edges;
    gray.convertTo(gray8, CV_8U, 255.0);
    cv::Canny(gray8, edges, options.canny_low, options.canny_high, 3, true);
    edges &= interior;
    cv::Mat near_boundary;  // keep features off the contour by feature_spacing
    cv::distanceTransform(roi, near_boundary, cv::DIST_L2, 3);
    const double cell = options.feature_spacing;
    std::map<std::pair<int, int>, std::vector<cv::Point>> grid;
    auto farEnough = [&](cv::Point p) {
      const int cx = int(p.x / cell), cy = int(p.y / cell);
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          auto it = grid.find({cx + dx, cy + dy});
          if (it == grid.end()) continue;
          for (const auto& q : it->second)
            if (std::hypot(double(p.x - q.x), double(p.y - q.y)) < cell) return false;
        }
      return true;
    };
    for (int y = 0; y < edges.rows; ++y)
      for (int x = 0; x < edges.cols; ++x) {
        if (!edges.at<unsigned char>(y, x) || near_boundary.at<float>(y, x) < cell) continue;
        if (cut_distance.at<float>(y, x) < cell) continue;
        if (seed_distance.at<float>(y, x) < cell) continue;
        const cv::Point p(x, y);
        if (!farEnough(p)) continue;
        grid[{int(x / cell), int(y / cell)}].push_back(p);
        feature_points.push_back(p);
        taken.at<unsigned char>(p) = 255;
      }
  }

  // 3. Spacing points: a grid of step max_spacing, each node kept when it is inside the ROI
  //    and no point so far lies within half a step.
  {
    cv::Mat dist;
    cv::distanceTransform(~taken, dist, cv::DIST_L2, 5);
    const double s = options.max_spacing;
    for (double y = s / 2; y < roi.rows; y += s)
      for (double x = s / 2; x < roi.cols; x += s) {
        const cv::Point p(int(std::lround(x)), int(std::lround(y)));
        if (p.x >= roi.cols || p.y >= roi.rows || !interior.at<unsigned char>(p)) continue;
        if (dist.at<float>(p) < 0.5 * s) continue;
        fill_points.push_back(p);
      }
  }

  // 4. Constrained Delaunay triangulation.
  Cdt cdt;
  for (const auto& poly : polygons) {
    std::vector<Cdt::Vertex_handle> vh;
    for (const auto& p : poly) vh.push_back(cdt.insert(K::Point_2(p.x, p.y)));
    for (size_t i = 0; i < vh.size(); ++i) {
      const auto a = vh[i], b = vh[(i + 1) % vh.size()];
      if (a != b) cdt.insert_constraint(a, b);
    }
  }
  // Cut polylines, split so no piece is longer than max_spacing; split points next to a
  // boundary point are left out (the user's own vertices are kept).
  cv::Mat boundary_distance;
  {
    cv::Mat boundary_pixels(roi.size(), CV_8UC1, cv::Scalar(0));
    for (const auto& p : boundary_points) boundary_pixels.at<unsigned char>(p) = 255;
    cv::distanceTransform(~boundary_pixels, boundary_distance, cv::DIST_L2, 5);
  }
  auto nearBoundary = [&](const cv::Point2d& p) {
    const int ix = int(std::lround(p.x)), iy = int(std::lround(p.y));
    if (ix < 0 || iy < 0 || ix >= roi.cols || iy >= roi.rows) return false;
    return boundary_distance.at<float>(iy, ix) < 0.5 * options.feature_spacing;
  };
  for (const auto& line : options.cut_polylines) {
    std::vector<Cdt::Vertex_handle> vh;
    for (size_t i = 0; i + 1 < line.size(); ++i) {
      const cv::Point2d a = line[i], b = line[i + 1];
      const int pieces = std::max(1, int(std::ceil(cv::norm(b - a) / options.max_spacing)));
      for (int k = 0; k < pieces; ++k) {
        const cv::Point2d p = a + (b - a) * (double(k) / pieces);
        if (k > 0 && nearBoundary(p)) continue;
        vh.push_back(cdt.insert(K::Point_2(p.x, p.y)));
      }
    }
    vh.push_back(cdt.insert(K::Point_2(line.back().x, line.back().y)));
    for (size_t i = 0; i + 1 < vh.size(); ++i)
      if (vh[i] != vh[i + 1]) cdt.insert_constraint(vh[i], vh[i + 1]);
  }
  // A constrained edge only on a cut polyline does not bound the ROI.
  auto onCut = [&](const cv::Point2d& a, const cv::Point2d& b) {
    for (const auto& line : options.cut_polylines)
      if (segmentOnPolyline(a, b, line)) return true;
    return false;
  };
  std::vector<std::vector<cv::Point2d>> contour_lines;  // closed ROI polygons as polylines
  for (const auto& poly : polygons) {
    std::vector<cv::Point2d> l(poly.begin(), poly.end());
    l.push_back(l.front());
    contour_lines.emplace_back(std::move(l));
  }
  auto bounds = [&](Cdt::Face_handle f, int i) {
    if (options.cut_polylines.empty()) return true;
    const auto& p = f->vertex(cdt.cw(i))->point();
    const auto& q = f->vertex(cdt.ccw(i))->point();
    const cv::Point2d a(p.x(), p.y()), b(q.x(), q.y());
    if (!onCut(a, b)) return true;
    for (const auto& l : contour_lines)
      if (segmentOnPolyline(a, b, l)) return true;
    return false;
  };
  std::vector<K::Point_2> free_points;
  for (const auto& p : feature_points) free_points.emplace_back(p.x, p.y);
  for (const auto& p : fill_points) free_points.emplace_back(p.x, p.y);
  cdt.insert(free_points.begin(), free_points.end());
  std::vector<Cdt::Vertex_handle> seed_handles;
  for (int i : seed_kept) seed_handles.push_back(cdt.insert(K::Point_2(options.seed_points[size_t(i)].x, options.seed_points[size_t(i)].y)));
  RETEX_CHECK_INPUT(cdt.dimension() == 2, subject,
                    "ROI too small to mesh: its points are collinear (a region one pixel thin or a few pixels)");
  markDomains(cdt, bounds);

  RoiMesh mesh;
  std::map<Cdt::Vertex_handle, int> index;
  std::set<std::pair<int, int>> feature_set;
  for (const auto& p : feature_points) feature_set.insert({p.x, p.y});
  auto vertexId = [&](Cdt::Vertex_handle v) {
    auto it = index.find(v);
    if (it != index.end()) return it->second;
    const int id = int(mesh.vertices.size());
    const cv::Point2d p(v->point().x(), v->point().y());
    mesh.vertices.push_back(p);
    const bool integral = p.x == std::round(p.x) && p.y == std::round(p.y);
    mesh.boundary.push_back(0);
    if (integral && feature_set.count({int(p.x), int(p.y)})) ++mesh.feature_points;
    index.emplace(v, id);
    return id;
  };
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    if (f->info().nesting % 2 != 1) continue;
    const auto& a = f->vertex(0)->point();
    const auto& b = f->vertex(1)->point();
    const auto& c = f->vertex(2)->point();
    if (!inRoi(roi, (a.x() + b.x() + c.x()) / 3, (a.y() + b.y() + c.y()) / 3)) continue;
    cv::Vec3i t(vertexId(f->vertex(0)), vertexId(f->vertex(1)), vertexId(f->vertex(2)));
    const double area = retexture::signedArea(mesh.vertices[size_t(t[0])], mesh.vertices[size_t(t[1])],
                                              mesh.vertices[size_t(t[2])]);
    if (std::abs(area) < 1e-9) continue;
    if (area < 0) std::swap(t[1], t[2]);
    mesh.triangles.push_back(t);
    for (int i = 0; i < 3; ++i)
      if (cdt.is_constrained({f, i}) && bounds(f, i)) {
        const int u = index[f->vertex(cdt.cw(i))], w = index[f->vertex(cdt.ccw(i))];
        mesh.boundary[size_t(u)] = mesh.boundary[size_t(w)] = 1;
      }
  }
  RETEX_CHECK_INPUT(!mesh.triangles.empty(), subject,
                    "ROI too small to mesh: no triangle fits inside it (thinner than a pixel or too few pixels)");
  mesh.seed_vertices.assign(options.seed_points.size(), -1);
  for (size_t k = 0; k < seed_kept.size(); ++k) {
    auto it = index.find(seed_handles[k]);
    if (it != index.end()) mesh.seed_vertices[size_t(seed_kept[k])] = it->second;
  }
  std::set<std::pair<int, int>> edges;
  for (const auto& t : mesh.triangles)
    for (int i = 0; i < 3; ++i) {
      const int a = t[i], b = t[(i + 1) % 3];
      edges.insert({std::min(a, b), std::max(a, b)});
    }
  for (const auto& [a, b] : edges) mesh.edges.emplace_back(a, b);
  return mesh;
}

cv::Mat meshOverlay(const cv::Mat& image, const RoiMesh& mesh) {
  cv::Mat rgb = image;
  if (image.channels() == 1) cv::cvtColor(image, rgb, cv::COLOR_GRAY2RGB);
  if (image.channels() == 4) cv::cvtColor(image, rgb, cv::COLOR_RGBA2RGB);
  cv::Mat out;
  rgb.convertTo(out, CV_32FC3);
  out *= 0.6;
  for (const auto& e : mesh.edges)
    cv::line(out, mesh.vertices[size_t(e[0])], mesh.vertices[size_t(e[1])], cv::Scalar(0.1, 1.0, 0.2), 1,
             cv::LINE_AA);
  for (size_t i = 0; i < mesh.vertices.size(); ++i)
    cv::circle(out, mesh.vertices[i], 1, mesh.boundary[i] ? cv::Scalar(0.2, 0.4, 1.0) : cv::Scalar(1.0, 0.2, 0.2),
               cv::FILLED);
  return out;
}

}  // namespace retex::retexture
