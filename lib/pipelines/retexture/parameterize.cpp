#include "pipelines/retexture/parameterize.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <limits>
#include <set>
#include <map>
#include <numeric>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::retexture {

void ParameterizeOptions::check() const {
  RETEX_CHECK_ARG(max_slant_deg > 0 && max_slant_deg < 90, "max_slant_deg", "max_slant_deg must be in (0, 90), got {}",
                  max_slant_deg);
  RETEX_CHECK_ARG(flip_weight >= 1, "flip_weight", "flip_weight must be >= 1, got {}", flip_weight);
  RETEX_CHECK_ARG(max_iterations >= 1 && max_iterations <= 10000, "max_iterations",
                  "max_iterations must be 1..10000, got {}", max_iterations);
  RETEX_CHECK_ARG(tolerance >= 0 && tolerance < 1, "tolerance", "tolerance must be in [0, 1), got {}", tolerance);
  RETEX_CHECK_ARG(key_power > 0, "key_power", "key_power must be > 0, got {}", key_power);
  for (const auto& p : pinned)
    RETEX_CHECK_ARG(p.vertex >= 0 && std::isfinite(p.uv.x) && std::isfinite(p.uv.y), "pinned",
                    "a pinned vertex needs an index >= 0 and finite coordinates, got {} at ({}, {})", p.vertex, p.uv.x,
                    p.uv.y);
  for (const auto& k : key_vectors)
    RETEX_CHECK_ARG(k.scale > 0 && std::isfinite(k.scale), "key_vectors", "key vector scale must be > 0, got {}",
                    k.scale);
  for (const auto& o : occlusions) {
    RETEX_CHECK_ARG(o.polyline.size() >= 2, "occlusions", "an occlusion polyline needs at least 2 points, got {}",
                    o.polyline.size());
    double length = 0;
    for (size_t i = 0; i < o.polyline.size(); ++i) {
      RETEX_CHECK_ARG(std::isfinite(o.polyline[i].x) && std::isfinite(o.polyline[i].y) &&
                          std::abs(o.polyline[i].x) < 1e6 && std::abs(o.polyline[i].y) < 1e6,
                      "occlusions", "occlusion polyline points must be finite pixel positions");
      if (i) length += cv::norm(o.polyline[i] - o.polyline[i - 1]);
    }
    RETEX_CHECK_ARG(length > 0, "occlusions", "an occlusion polyline must have a non-zero length");
    RETEX_CHECK_ARG(o.virtual_distance > 0 && o.virtual_distance < 1e6, "occlusions",
                    "virtual distance must be in (0, 1e6) pixels, got {}", o.virtual_distance);
  }
}

namespace {

cv::Vec3f normalAt(const cv::Mat& normals, double x, double y) {
  const int ix = std::clamp(int(std::lround(x)), 0, normals.cols - 1);
  const int iy = std::clamp(int(std::lround(y)), 0, normals.rows - 1);
  return normals.at<cv::Vec3f>(iy, ix);
}

double keyScale(const std::vector<KeyVector>& keys, double power, cv::Point2d p) {
  if (keys.empty()) return 1.0;
  double num = 0, den = 0;
  for (const auto& k : keys) {
    const double d = cv::norm(p - k.position);
    if (d < 1e-9) return k.scale;
    const double w = std::pow(d, -power);
    num += w * k.scale;
    den += w;
  }
  return num / den;
}

}  // namespace

std::vector<double> edgeLengths(const RoiMesh& mesh, const cv::Mat& normals, const ParameterizeOptions& options) {
  options.check();
  RETEX_CHECK(normals.type() == CV_32FC3, "edgeLengths: normals must be CV_32FC3");
  const double min_nz = std::cos(options.max_slant_deg * CV_PI / 180.0);
  std::vector<double> lengths;
  lengths.reserve(mesh.edges.size());
  for (const auto& e : mesh.edges) {
    const cv::Point2d a = mesh.vertices[size_t(e[0])], b = mesh.vertices[size_t(e[1])];
    const double d = cv::norm(b - a);
    const cv::Point2d t = (b - a) / d;
    const int steps = std::max(1, int(std::ceil(d)));
    double l = 0;
    for (int s = 0; s < steps; ++s) {
      const cv::Point2d p = a + (b - a) * ((s + 0.5) / steps);  // midpoint rule
      const cv::Vec3f n = normalAt(normals, p.x, p.y);
      const double nz = std::max(min_nz, std::abs(double(n[2])));
      const double slope = (double(n[0]) * t.x + double(n[1]) * t.y) / nz;  // g·t = -(n·t)/n_z, sign irrelevant
      l += (d / steps) * std::sqrt(1.0 + slope * slope);
    }
    l *= keyScale(options.key_vectors, options.key_power, 0.5 * (a + b));
    lengths.push_back(l);
  }
  return lengths;
}

double StretchEnergy::value(const Eigen::VectorXd& x, Eigen::VectorXd* grad) const {
  if (grad) grad->setZero(x.size());
  double e = 0;
  for (size_t k = 0; k < edges.size(); ++k) {
    const int i = edges[k][0], j = edges[k][1];
    const double dx = x[2 * i] - x[2 * j], dy = x[2 * i + 1] - x[2 * j + 1];
    const double l2 = lengths[k] * lengths[k];
    const double r = dx * dx + dy * dy - l2;
    e += weights[k] * r * r / l2;
    if (grad) {
      const double c = 4.0 * weights[k] * r / l2;  // the residual to the first power
      (*grad)[2 * i] += c * dx;
      (*grad)[2 * i + 1] += c * dy;
      (*grad)[2 * j] -= c * dx;
      (*grad)[2 * j + 1] -= c * dy;
    }
  }
  return e;
}

namespace {

double texArea(const Eigen::VectorXd& x, const cv::Vec3i& t) {
  auto p = [&](int i) { return cv::Point2d(x[2 * i], x[2 * i + 1]); };
  return signedArea(p(t[0]), p(t[1]), p(t[2]));
}

}  // namespace

int flippedTriangles(const RoiMesh& mesh, const Eigen::VectorXd& x) {
  int n = 0;
  for (const auto& t : mesh.triangles)
    if (texArea(x, t) <= 0) ++n;
  return n;
}

std::vector<double> flipWeights(const RoiMesh& mesh, const Eigen::VectorXd& x, double flip_weight) {
  std::vector<double> w(mesh.edges.size(), 1.0);
  bool any = false;
  for (const auto& t : mesh.triangles)
    if (texArea(x, t) <= 0) any = true;
  if (!any) return w;
  // An edge (i, j) is next to a flipped triangle when both ends belong to one.
  std::vector<std::vector<int>> tri_of(mesh.vertices.size());
  for (size_t ti = 0; ti < mesh.triangles.size(); ++ti)
    if (texArea(x, mesh.triangles[ti]) <= 0)
      for (int k = 0; k < 3; ++k) tri_of[size_t(mesh.triangles[ti][k])].push_back(int(ti));
  for (size_t k = 0; k < mesh.edges.size(); ++k) {
    const auto& a = tri_of[size_t(mesh.edges[k][0])];
    const auto& b = tri_of[size_t(mesh.edges[k][1])];
    for (int t : a)
      if (std::find(b.begin(), b.end(), t) != b.end()) {
        w[k] = flip_weight;
        break;
      }
  }
  return w;
}

namespace {

// The least-squares similarity to ≈ a (from - cf) + ct of two point sets, in complex form
// (a = scale · e^{i angle}; a = 1 when the sets give no direction).
struct Similarity2 {
  std::complex<double> a{1, 0}, cf{0, 0}, ct{0, 0};
  std::complex<double> cross{0, 0};  // sum of conj(f) t over the centred sets: (dot, cross) products
  cv::Point2d apply(const cv::Point2d& p) const {
    const std::complex<double> q = a * (std::complex<double>(p.x, p.y) - cf) + ct;
    return {q.real(), q.imag()};
  }
};

Similarity2 fitSimilarity2(const std::vector<cv::Point2d>& from, const std::vector<cv::Point2d>& to) {
  RETEX_CHECK(from.size() == to.size() && !from.empty(), "fitSimilarity2: point sets differ in size");
  Similarity2 s;
  for (size_t i = 0; i < from.size(); ++i) {
    s.cf += std::complex<double>(from[i].x, from[i].y);
    s.ct += std::complex<double>(to[i].x, to[i].y);
  }
  s.cf /= double(from.size());
  s.ct /= double(to.size());
  double den = 0;
  for (size_t i = 0; i < from.size(); ++i) {
    const std::complex<double> f = std::complex<double>(from[i].x, from[i].y) - s.cf;
    s.cross += std::conj(f) * (std::complex<double>(to[i].x, to[i].y) - s.ct);
    den += std::norm(f);
  }
  if (den > 1e-12 && std::abs(s.cross) > 1e-12) s.a = s.cross / den;
  return s;
}

}  // namespace

std::vector<cv::Point2d> alignRigid(const std::vector<cv::Point2d>& from, const std::vector<cv::Point2d>& to) {
  RETEX_CHECK(from.size() == to.size() && !from.empty(), "alignRigid: point sets differ in size");
  Similarity2 s = fitSimilarity2(from, to);
  // The rotation alone: angle = atan2(cross, dot) (0 when both vanish).
  s.a = s.cross == std::complex<double>(0, 0) ? std::complex<double>(1, 0) : s.cross / std::abs(s.cross);
  std::vector<cv::Point2d> out(from.size());
  for (size_t i = 0; i < from.size(); ++i) out[i] = s.apply(from[i]);
  return out;
}


OcclusionCut cutOcclusions(const RoiMesh& mesh, const std::vector<double>& lengths, const ParameterizeOptions& options) {
  options.check();
  RETEX_CHECK(lengths.size() == mesh.edges.size(), "cutOcclusions: {} lengths for {} edges", lengths.size(),
              mesh.edges.size());
  OcclusionCut cut;
  cut.mesh = mesh;
  cut.lengths = lengths;
  cut.source.resize(mesh.vertices.size());
  std::iota(cut.source.begin(), cut.source.end(), 0);
  cut.occlusion_points.assign(options.occlusions.size(), 0);
  if (options.occlusions.empty()) return cut;

  // 1. Mesh edges on a polyline: edge (i < j) -> occlusion index.
  std::map<std::pair<int, int>, int> cut_of;
  std::map<std::pair<int, int>, double> length_of;
  for (size_t k = 0; k < mesh.edges.size(); ++k) {
    const int i = mesh.edges[k][0], j = mesh.edges[k][1];
    length_of[{std::min(i, j), std::max(i, j)}] = lengths[k];
    for (size_t o = 0; o < options.occlusions.size(); ++o)
      if (segmentOnPolyline(mesh.vertices[size_t(i)], mesh.vertices[size_t(j)], options.occlusions[o].polyline)) {
        cut_of[{std::min(i, j), std::max(i, j)}] = int(o);
        break;
      }
  }
  cut.cut_edges = int(cut_of.size());
  if (cut_of.empty()) return cut;
  auto isCut = [&](int a, int b) { return cut_of.count({std::min(a, b), std::max(a, b)}) > 0; };

  // 2. Per cut vertex, its triangles grouped into fans: two triangles around v are in one fan
  //    when they share an edge (v, w) that is not cut. One fan: v stays one point.
  std::vector<std::vector<int>> tris_of(mesh.vertices.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int c = 0; c < 3; ++c) tris_of[size_t(mesh.triangles[t][c])].push_back(int(t));
  std::vector<std::vector<int>> cut_neighbours(mesh.vertices.size());
  for (const auto& [e, o] : cut_of) {
    cut_neighbours[size_t(e.first)].push_back(e.second);
    cut_neighbours[size_t(e.second)].push_back(e.first);
  }
  // Which side of cut edge (a, b) triangle t lies on: +1 where (polyline direction) x (centroid -
  // edge midpoint) > 0 (the original's side; "left" below), -1 the other (the virtual point's).
  auto sideOf = [&](int a, int b, int t) {
    const auto& poly = options.occlusions[size_t(cut_of.at({std::min(a, b), std::max(a, b)}))].polyline;
    const cv::Point2d pa = mesh.vertices[size_t(a)], pb = mesh.vertices[size_t(b)], mid = 0.5 * (pa + pb);
    // Direction of the polyline segment nearest to the edge midpoint.
    cv::Point2d dir(1, 0);
    double best = std::numeric_limits<double>::infinity();
    for (size_t s = 0; s + 1 < poly.size(); ++s) {
      const double d = distanceToPolyline(mid, {poly[s], poly[s + 1]});
      if (d < best && cv::norm(poly[s + 1] - poly[s]) > 0) best = d, dir = poly[s + 1] - poly[s];
    }
    cv::Point2d c(0, 0);
    for (int k = 0; k < 3; ++k) c += mesh.vertices[size_t(mesh.triangles[size_t(t)][k])] / 3.0;
    const cv::Point2d r = c - mid;
    return dir.x * r.y - dir.y * r.x > 0 ? +1 : -1;
  };
  std::vector<int> left_copy(mesh.vertices.size(), -1), right_copy(mesh.vertices.size(), -1);
  std::vector<cv::Point2d> right_dir(mesh.vertices.size());
  for (int v = 0; v < int(mesh.vertices.size()); ++v) {
    if (cut_neighbours[size_t(v)].empty()) continue;
    const auto& tris = tris_of[size_t(v)];
    std::vector<int> group(tris.size());
    std::iota(group.begin(), group.end(), 0);
    std::function<int(int)> find = [&](int g) { return group[size_t(g)] == g ? g : group[size_t(g)] = find(group[size_t(g)]); };
    auto other = [&](int t, int w) {  // does triangle t hold edge (v, w)?
      const auto& f = mesh.triangles[size_t(t)];
      return f[0] == w || f[1] == w || f[2] == w;
    };
    for (size_t p = 0; p < tris.size(); ++p)
      for (size_t q = p + 1; q < tris.size(); ++q) {
        const auto& f = mesh.triangles[size_t(tris[p])];
        for (int k = 0; k < 3; ++k) {
          const int w = f[k];
          if (w == v || !other(tris[q], w) || isCut(v, w)) continue;
          group[size_t(find(int(p)))] = find(int(q));
        }
      }
    std::map<int, int> copy_of_group;  // root -> vertex index
    for (size_t p = 0; p < tris.size(); ++p) copy_of_group[find(int(p))] = -1;
    if (copy_of_group.size() < 2) continue;
    // The fan left of the first cut edge keeps v; every other fan gets a virtual point.
    int left_root = -1, right_root = -1;
    cv::Point2d dir;
    for (int w : cut_neighbours[size_t(v)]) {
      for (size_t p = 0; p < tris.size(); ++p) {
        if (!other(tris[p], w)) continue;
        (sideOf(v, w, tris[p]) > 0 ? left_root : right_root) = find(int(p));
      }
      if (left_root >= 0 && right_root >= 0 && left_root != right_root) {
        const cv::Point2d t = mesh.vertices[size_t(w)] - mesh.vertices[size_t(v)];
        dir = cv::Point2d(-t.y, t.x) / cv::norm(t);  // across the cut; oriented towards the right fan below
        break;
      }
      left_root = right_root = -1;
    }
    if (left_root < 0) left_root = copy_of_group.begin()->first;
    for (auto& [root, index] : copy_of_group) {
      if (root == left_root) {
        index = v;
        continue;
      }
      index = int(cut.mesh.vertices.size());
      cut.mesh.vertices.push_back(mesh.vertices[size_t(v)]);
      cut.mesh.boundary.push_back(mesh.boundary[size_t(v)]);
      cut.source.push_back(v);
      ++cut.virtual_points;
    }
    for (size_t p = 0; p < tris.size(); ++p) {
      auto& f = cut.mesh.triangles[size_t(tris[p])];
      for (int k = 0; k < 3; ++k)
        if (f[k] == v) f[k] = copy_of_group[find(int(p))];
    }
    if (right_root >= 0 && right_root != left_root) {
      left_copy[size_t(v)] = v;
      right_copy[size_t(v)] = copy_of_group[right_root];
      right_dir[size_t(v)] = dir;
    }
  }

  // 3. Edges of the split mesh (their lengths are the input edges'), then the virtual edges.
  std::set<std::pair<int, int>> edges;
  for (const auto& t : cut.mesh.triangles)
    for (int i = 0; i < 3; ++i) {
      const int a = t[i], b = t[(i + 1) % 3];
      edges.insert({std::min(a, b), std::max(a, b)});
    }
  cut.mesh.edges.clear();
  cut.lengths.clear();
  for (const auto& [a, b] : edges) {
    cut.mesh.edges.emplace_back(a, b);
    const int sa = cut.source[size_t(a)], sb = cut.source[size_t(b)];
    cut.lengths.push_back(length_of.at({std::min(sa, sb), std::max(sa, sb)}));
  }
  auto distanceAt = [&](int v) {
    // The virtual distance of v's polyline, times the key-vector scale at v.
    const int w = cut_neighbours[size_t(v)].front();
    const double d = options.occlusions[size_t(cut_of.at({std::min(v, w), std::max(v, w)}))].virtual_distance;
    return d * keyScale(options.key_vectors, options.key_power, mesh.vertices[size_t(v)]);
  };
  auto& ve = cut.virtual_edges;
  for (int v = 0; v < int(mesh.vertices.size()); ++v) {
    if (right_copy[size_t(v)] < 0) continue;
    // Orient the start direction towards the right copy's triangles.
    cv::Point2d c(0, 0);
    int count = 0;
    for (int t : tris_of[size_t(v)]) {
      const auto& f = cut.mesh.triangles[size_t(t)];
      if (f[0] != right_copy[size_t(v)] && f[1] != right_copy[size_t(v)] && f[2] != right_copy[size_t(v)]) continue;
      for (int k = 0; k < 3; ++k) c += cut.mesh.vertices[size_t(f[k])];
      count += 3;
    }
    cv::Point2d dir = right_dir[size_t(v)];
    if (count > 0 && dir.dot(c / count - mesh.vertices[size_t(v)]) < 0) dir = -dir;
    ve.pairs.emplace_back(left_copy[size_t(v)], right_copy[size_t(v)]);
    ve.lengths.push_back(distanceAt(v));
    const int w = cut_neighbours[size_t(v)].front();
    ++cut.occlusion_points[size_t(cut_of.at({std::min(v, w), std::max(v, w)}))];
    ve.directions.push_back(dir);
  }
  for (const auto& [e, o] : cut_of) {
    const int a = e.first, b = e.second;
    if (right_copy[size_t(a)] < 0 || right_copy[size_t(b)] < 0) continue;
    const double d = 0.5 * (distanceAt(a) + distanceAt(b));
    const double l = length_of.at(e);
    const double diag = std::sqrt(d * d + l * l);
    for (const auto& [p, q] : {std::pair{left_copy[size_t(a)], right_copy[size_t(b)]},
                               std::pair{left_copy[size_t(b)], right_copy[size_t(a)]}}) {
      ve.pairs.emplace_back(p, q);
      ve.lengths.push_back(diag);
      ve.directions.emplace_back(0, 0);  // diagonals: no start offset of their own
    }
  }
  return cut;
}

std::vector<cv::Point2d> parameterize(const RoiMesh& mesh, const std::vector<double>& lengths,
                                      const ParameterizeOptions& options, ParameterizeReport* report,
                                      const VirtualEdges& virtual_edges) {
  options.check();
  RETEX_CHECK(lengths.size() == mesh.edges.size(), "parameterize: {} lengths for {} edges", lengths.size(),
              mesh.edges.size());
  const int n = int(mesh.vertices.size());
  const size_t nv = virtual_edges.pairs.size();
  RETEX_CHECK(virtual_edges.lengths.size() == nv && virtual_edges.directions.size() == nv,
              "parameterize: virtual edges, lengths and directions differ in count");
  for (size_t k = 0; k < nv; ++k)
    RETEX_CHECK(virtual_edges.pairs[k][0] >= 0 && virtual_edges.pairs[k][1] >= 0 && virtual_edges.pairs[k][0] < n &&
                    virtual_edges.pairs[k][1] < n && virtual_edges.lengths[k] > 0 &&
                    std::isfinite(virtual_edges.lengths[k]),
                "parameterize: virtual edge {} is out of range or has no positive length", k);
  Eigen::VectorXd x(2 * n);
  for (int i = 0; i < n; ++i) {
    x[2 * i] = mesh.vertices[size_t(i)].x;
    x[2 * i + 1] = mesh.vertices[size_t(i)].y;
  }
  // Pinned vertices. The start: the free solution (no pins, no flips) moved by the least-squares
  // similarity from its pinned vertices onto their coordinates, then bent onto the pins exactly
  // by the harmonic extension of the pins' remaining displacements (uniform graph Laplacian over
  // the mesh edges, the pins as Dirichlet values): consistent pins start at the answer.
  std::vector<char> fixed(size_t(n), 0);
  if (!options.pinned.empty()) {
    for (const auto& p : options.pinned) {
      RETEX_CHECK(p.vertex < n, "parameterize: pinned vertex {} of a mesh of {} vertices", p.vertex, n);
      RETEX_CHECK(!fixed[size_t(p.vertex)], "parameterize: vertex {} pinned twice", p.vertex);
      fixed[size_t(p.vertex)] = 1;
    }
    ParameterizeOptions free_options = options;
    free_options.pinned.clear();
    const std::vector<cv::Point2d> free_uv = parameterize(mesh, lengths, free_options, nullptr, virtual_edges);
    std::vector<cv::Point2d> at_pins, pins;
    for (const auto& p : options.pinned) {
      at_pins.push_back(free_uv[size_t(p.vertex)]);
      pins.push_back(p.uv);
    }
    const Similarity2 sim = fitSimilarity2(at_pins, pins);
    std::vector<std::complex<double>> q(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      const cv::Point2d m = sim.apply(free_uv[size_t(i)]);
      q[size_t(i)] = {m.x, m.y};
    }
    // Harmonic extension of the pins' displacements over the free vertices.
    std::vector<std::complex<double>> disp(static_cast<size_t>(n), 0.0);
    for (const auto& p : options.pinned) disp[size_t(p.vertex)] = std::complex<double>(p.uv.x, p.uv.y) - q[size_t(p.vertex)];
    std::vector<int> slot(size_t(n), -1);
    int nf = 0;
    for (int i = 0; i < n; ++i)
      if (!fixed[size_t(i)]) slot[size_t(i)] = nf++;
    if (nf > 0) {
      std::vector<Eigen::Triplet<double>> lt;
      Eigen::VectorXd bx = Eigen::VectorXd::Zero(nf), by = Eigen::VectorXd::Zero(nf);
      std::vector<double> degree(size_t(nf), 0.0);
      for (const auto& e : mesh.edges)
        for (const auto& [i, j] : {std::pair{e[0], e[1]}, std::pair{e[1], e[0]}}) {
          const int si = slot[size_t(i)];
          if (si < 0) continue;
          degree[size_t(si)] += 1;
          if (slot[size_t(j)] >= 0) {
            lt.emplace_back(si, slot[size_t(j)], -1.0);
          } else {
            bx[si] += disp[size_t(j)].real();
            by[si] += disp[size_t(j)].imag();
          }
        }
      for (int k = 0; k < nf; ++k) lt.emplace_back(k, k, degree[size_t(k)] + 1e-9);  // isolated vertices stay put
      Eigen::SparseMatrix<double> L(nf, nf);
      L.setFromTriplets(lt.begin(), lt.end());
      Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(L);
      RETEX_CHECK(ldlt.info() == Eigen::Success, "parameterize: the pins' harmonic extension failed to factorize");
      const Eigen::VectorXd dx = ldlt.solve(bx), dy = ldlt.solve(by);
      for (int i = 0; i < n; ++i)
        if (slot[size_t(i)] >= 0) disp[size_t(i)] = {dx[slot[size_t(i)]], dy[slot[size_t(i)]]};
    }
    for (int i = 0; i < n; ++i) {
      x[2 * i] = q[size_t(i)].real() + disp[size_t(i)].real();
      x[2 * i + 1] = q[size_t(i)].imag() + disp[size_t(i)].imag();
    }
    for (const auto& p : options.pinned) {
      x[2 * p.vertex] = p.uv.x;
      x[2 * p.vertex + 1] = p.uv.y;
    }
  }
  // The virtual points start a fraction of a pixel into their side (at the original point a
  // virtual edge has neither gradient nor curvature), less where that would flip a triangle.
  if (nv > 0 && options.pinned.empty()) {  // with pins the free solution already separated them
    const Eigen::VectorXd x0 = x;
    for (double delta = 0.5; delta > 1e-4; delta *= 0.5) {
      x = x0;
      for (size_t k = 0; k < nv; ++k) {
        const int j = virtual_edges.pairs[k][1];
        x[2 * j] += delta * virtual_edges.directions[k].x;
        x[2 * j + 1] += delta * virtual_edges.directions[k].y;
      }
      if (flippedTriangles(mesh, x) == 0) break;
    }
    if (flippedTriangles(mesh, x) > 0) x = x0;
  }
  for (double l : lengths) RETEX_CHECK(l > 0 && std::isfinite(l), "parameterize: edge length {} is not positive", l);
  // Energy terms: the mesh edges, then the virtual edges (weight 1: they bound no triangle).
  StretchEnergy energy{mesh.edges, lengths, {}};
  for (size_t k = 0; k < nv; ++k) {
    energy.edges.push_back(virtual_edges.pairs[k]);
    energy.lengths.push_back(virtual_edges.lengths[k]);
  }
  auto weightsAt = [&](const Eigen::VectorXd& at) {
    std::vector<double> w = flipWeights(mesh, at, options.flip_weight);
    w.resize(energy.edges.size(), 1.0);
    return w;
  };
  energy.weights = weightsAt(x);
  // No step may add a flipped triangle (from the image layout there are none; pins may start some).
  int flips = flippedTriangles(mesh, x);
  ParameterizeReport rep;
  Eigen::VectorXd grad;
  double e = energy.value(x, &grad);
  rep.initial_energy = e;
  double lambda = 1e-6;  // Levenberg-Marquardt damping, relative to the mean Hessian diagonal
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  bool analyzed = false;
  for (int it = 0; it < options.max_iterations; ++it) {
    // Hessian with the r·I term clipped at r >= 0 (positive semi-definite).
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(energy.edges.size() * 16 + size_t(2 * n));
    double diag_sum = 0;
    for (size_t k = 0; k < energy.edges.size(); ++k) {
      const int i = energy.edges[k][0], j = energy.edges[k][1];
      const double dx = x[2 * i] - x[2 * j], dy = x[2 * i + 1] - x[2 * j + 1];
      const double l2 = energy.lengths[k] * energy.lengths[k];
      const double r = std::max(0.0, dx * dx + dy * dy - l2);
      const double c = 4.0 * energy.weights[k] / l2;
      const double h[2][2] = {{c * (r + 2 * dx * dx), c * 2 * dx * dy}, {c * 2 * dx * dy, c * (r + 2 * dy * dy)}};
      diag_sum += 2 * (h[0][0] + h[1][1]);
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) {
          trip.emplace_back(2 * i + a, 2 * i + b, h[a][b]);
          trip.emplace_back(2 * j + a, 2 * j + b, h[a][b]);
          trip.emplace_back(2 * i + a, 2 * j + b, -h[a][b]);
          trip.emplace_back(2 * j + a, 2 * i + b, -h[a][b]);
        }
    }
    const double diag_mean = std::max(1e-12, diag_sum / (2 * n));
    bool accepted = false;
    for (int attempt = 0; attempt < 12 && !accepted; ++attempt) {
      std::vector<Eigen::Triplet<double>> t2;
      t2.reserve(trip.size() + size_t(2 * n));
      for (const auto& t : trip)  // pinned coordinates: no coupling (their rows and columns are identity)
        if (!fixed[size_t(t.row() / 2)] && !fixed[size_t(t.col() / 2)]) t2.push_back(t);
      for (int i = 0; i < 2 * n; ++i) t2.emplace_back(i, i, fixed[size_t(i / 2)] ? 1.0 : lambda * diag_mean);
      Eigen::SparseMatrix<double> H(2 * n, 2 * n);
      H.setFromTriplets(t2.begin(), t2.end());
      if (!analyzed) {
        solver.analyzePattern(H);
        analyzed = true;
      }
      solver.factorize(H);
      if (solver.info() != Eigen::Success) {
        lambda *= 10;
        continue;
      }
      Eigen::VectorXd rhs = -grad;
      for (int i = 0; i < 2 * n; ++i)
        if (fixed[size_t(i / 2)]) rhs[i] = 0;  // pinned coordinates do not move
      const Eigen::VectorXd step = solver.solve(rhs);
      // Backtracking line search: sufficient decrease, no flipped triangle.
      double alpha = 1.0;
      const double slope = grad.dot(step);
      for (int ls = 0; ls < 20; ++ls, alpha *= 0.5) {
        const Eigen::VectorXd xn = x + alpha * step;
        const int flips_n = flippedTriangles(mesh, xn);
        if (flips_n > flips) continue;
        const double en = energy.value(xn);
        if (en <= e + 1e-4 * alpha * slope) {
          const double decrease = (e - en) / std::max(e, 1e-300);
          x = xn;
          flips = flips_n;
          energy.weights = weightsAt(x);
          e = energy.value(x, &grad);
          accepted = true;
          lambda = std::max(1e-9, lambda * (alpha == 1.0 ? 0.3 : 1.0));
          rep.iterations = it + 1;
          if (decrease < options.tolerance) it = options.max_iterations;  // converged
          break;
        }
      }
      if (!accepted) lambda *= 10;
    }
    if (!accepted) break;  // no descent step exists at this damping: a (local) minimum
  }
  rep.energy = e;
  rep.flipped = flippedTriangles(mesh, x);
  double stretch = 0;
  for (size_t k = 0; k < mesh.edges.size(); ++k) {
    const int i = mesh.edges[k][0], j = mesh.edges[k][1];
    stretch += std::abs(std::hypot(x[2 * i] - x[2 * j], x[2 * i + 1] - x[2 * j + 1]) / lengths[k] - 1.0);
  }
  rep.mean_relative_stretch = stretch / double(std::max<size_t>(1, mesh.edges.size()));
  double gap = 0;
  for (size_t k = 0; k < nv; ++k) {
    if (virtual_edges.directions[k] == cv::Point2d(0, 0)) continue;  // diagonals
    const int i = virtual_edges.pairs[k][0], j = virtual_edges.pairs[k][1];
    gap += std::hypot(x[2 * i] - x[2 * j], x[2 * i + 1] - x[2 * j + 1]);
    ++rep.virtual_pairs;
  }
  rep.mean_virtual_gap = rep.virtual_pairs ? gap / rep.virtual_pairs : 0;
  if (report) *report = rep;
  std::vector<cv::Point2d> uv(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) uv[size_t(i)] = {x[2 * i], x[2 * i + 1]};
  if (!options.pinned.empty()) return uv;  // the pins fix the frame
  return alignRigid(uv, mesh.vertices);
}

cv::Mat textureSpacePreview(const RoiMesh& mesh, const std::vector<cv::Point2d>& uv, cv::Size size) {
  cv::Mat out(size, CV_32FC3, cv::Scalar(0, 0, 0));
  if (uv.empty()) return out;
  double x0 = uv[0].x, x1 = x0, y0 = uv[0].y, y1 = y0;
  for (const auto& p : uv) {
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  }
  const double margin = 8;
  const double s = std::min((size.width - 2 * margin) / std::max(1e-9, x1 - x0),
                            (size.height - 2 * margin) / std::max(1e-9, y1 - y0));
  auto map = [&](const cv::Point2d& p) { return cv::Point2d(margin + (p.x - x0) * s, margin + (p.y - y0) * s); };
  for (const auto& e : mesh.edges)
    cv::line(out, map(uv[size_t(e[0])]), map(uv[size_t(e[1])]), cv::Scalar(1, 1, 1), 1, cv::LINE_AA);
  return out;
}

}  // namespace retex::retexture
