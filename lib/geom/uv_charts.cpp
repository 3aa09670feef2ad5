// Per-part UV charts: segmentation by normal deviation, projection + ARAP, texel scale,
// up-direction alignment by RANSAC, skyline packing. See uv_charts.h for the stages.
#include "geom/uv_charts.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numeric>
#include <queue>
#include <unordered_map>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "core/error.h"
#include "core/log.h"
#include "core/rng.h"
#include "core/summary.h"
#include "geom/uv_detail.h"

namespace retex::geom {

namespace {

constexpr double kPi = 3.14159265358979323846;
using V2 = cv::Vec2d;
using V3 = cv::Vec3d;

double deg(double r) { return r * 180.0 / kPi; }
double rad(double d) { return d * kPi / 180.0; }
// Angle wrapped into (-pi, pi].
double wrapAngle(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}
bool finite3(const V3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }
double cross2(const V2& a, const V2& b) { return a[0] * b[1] - a[1] * b[0]; }

// The mesh as welded triangles.
struct Geometry {
  struct Face {
    std::array<int, 3> v{};                        // welded vertex ids, stored corner order
    std::array<io::TriMesh::HalfedgeHandle, 3> h;  // h[k] points to corner k's vertex
    V3 n{0, 0, 0};                                 // unit normal of the stored winding
    double area = 0;
    int part = 0;
    bool degenerate = false;
  };
  std::vector<Face> faces;
  std::vector<V3> points;  // welded positions
  // Edge neighbours: per face and edge k (corner k -> k+1), the other face (-1 none) and
  // whether it traverses the edge in the same direction (then its winding is reversed).
  std::vector<std::array<int, 3>> nb;
  std::vector<std::array<bool, 3>> nb_same;
  double total_area = 0;
};

Geometry buildGeometry(const io::Mesh& mesh, double degenerate_area) {
  Geometry g;
  const auto& tri = mesh.tri;
  struct KeyHash {
    size_t operator()(const std::array<std::uint32_t, 3>& k) const {
      std::uint64_t h = mix64(k[0]) ^ (mix64(k[1]) * 3) ^ (mix64(k[2]) * 7);
      return size_t(h);
    }
  };
  std::unordered_map<std::array<std::uint32_t, 3>, int, KeyHash> weld;
  std::vector<int> vweld(tri.n_vertices(), -1);
  for (auto v : tri.vertices()) {
    const auto& p = tri.point(v);
    RETEX_CHECK_INPUT(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]), "mesh",
                      "vertex {} has a non-finite position", v.idx());
    std::array<std::uint32_t, 3> key;
    for (int c = 0; c < 3; ++c) {
      const float x = p[c] == 0.0f ? 0.0f : p[c];  // -0 == +0
      std::memcpy(&key[c], &x, 4);
    }
    auto [it, added] = weld.emplace(key, int(g.points.size()));
    if (added) g.points.push_back(V3(p[0], p[1], p[2]));
    vweld[v.idx()] = it->second;
  }
  const auto [lo, hi] = mesh.bounds();
  const double diag2 = double((hi - lo).sqrnorm());
  const double min_area = degenerate_area * diag2;
  g.faces.resize(tri.n_faces());
  for (auto f : tri.faces()) {
    auto& F = g.faces[f.idx()];
    int k = 0;
    for (auto h : tri.fh_range(f)) {
      if (k < 3) {
        F.h[k] = h;
        F.v[k] = vweld[tri.to_vertex_handle(h).idx()];
      }
      ++k;
    }
    RETEX_CHECK(k == 3, "face {} is not a triangle", f.idx());
    F.part = mesh.partOf(f);
    const V3 a = g.points[F.v[0]], b = g.points[F.v[1]], c = g.points[F.v[2]];
    const V3 cr = (b - a).cross(c - a);
    const double len = cv::norm(cr);
    F.area = 0.5 * len;
    F.degenerate = F.v[0] == F.v[1] || F.v[1] == F.v[2] || F.v[0] == F.v[2] || !(F.area > min_area) || len == 0;
    if (!F.degenerate) {
      F.n = cr / len;
      g.total_area += F.area;
    }
  }
  // Edge adjacency: sort directed edges by their undirected key.
  struct E {
    int a, b, face, k;
  };
  std::vector<E> edges;
  edges.reserve(3 * g.faces.size());
  for (int f = 0; f < int(g.faces.size()); ++f) {
    if (g.faces[f].degenerate) continue;
    for (int k = 0; k < 3; ++k) {
      const int a = g.faces[f].v[k], b = g.faces[f].v[(k + 1) % 3];
      edges.push_back({std::min(a, b), std::max(a, b), f, k});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const E& x, const E& y) {
    return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.face < y.face;
  });
  g.nb.assign(g.faces.size(), {-1, -1, -1});
  g.nb_same.assign(g.faces.size(), {false, false, false});
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && edges[j].a == edges[i].a && edges[j].b == edges[i].b) ++j;
    if (j - i == 2) {  // manifold edge; more faces on one edge make it a boundary
      const E& x = edges[i];
      const E& y = edges[i + 1];
      if (x.face != y.face && g.faces[x.face].part == g.faces[y.face].part) {
        const bool xdir = g.faces[x.face].v[x.k] == x.a, ydir = g.faces[y.face].v[y.k] == y.a;
        g.nb[x.face][x.k] = y.face;
        g.nb[y.face][y.k] = x.face;
        g.nb_same[x.face][x.k] = g.nb_same[y.face][y.k] = xdir == ydir;
      }
    }
    i = j;
  }
  return g;
}

// A chart's faces with their orientation relative to the chart (+1 stored winding, -1 reversed).
struct ChartFaces {
  int part = 0;
  std::vector<int> faces;
  std::vector<signed char> sign;
  int splits = 0;
};

// Region growing by normal deviation over the faces `faces` (all of one part).
std::vector<ChartFaces> segment(const Geometry& g, const std::vector<int>& faces, double angle_limit_deg,
                                std::vector<int>& assigned /* per mesh face, -1 free; scratch */) {
  const double cos_limit = std::cos(rad(angle_limit_deg));
  std::vector<int> order(faces);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return g.faces[a].area > g.faces[b].area; });
  std::vector<ChartFaces> charts;
  struct Cand {
    double dev;
    int face;
    signed char sign;
    bool operator<(const Cand& o) const { return dev != o.dev ? dev > o.dev : face > o.face; }  // min-heap
  };
  for (int seed : order) {
    if (assigned[seed] >= 0) continue;
    ChartFaces c;
    c.part = g.faces[seed].part;
    const int id = int(charts.size());
    const V3 ns = g.faces[seed].n;
    V3 sum(0, 0, 0);
    std::priority_queue<Cand> q;
    q.push({0.0, seed, 1});
    while (!q.empty()) {
      const Cand cd = q.top();
      q.pop();
      if (assigned[cd.face] >= 0) continue;
      const auto& F = g.faces[cd.face];
      const V3 n = F.n * double(cd.sign);
      if (!c.faces.empty()) {
        if (n.dot(ns) < cos_limit) continue;
        const double len = cv::norm(sum);
        if (len > 0 && n.dot(sum) / len < cos_limit) continue;
      }
      assigned[cd.face] = id;
      c.faces.push_back(cd.face);
      c.sign.push_back(cd.sign);
      sum += F.area * n;
      for (int k = 0; k < 3; ++k) {
        const int o = g.nb[cd.face][k];
        if (o < 0 || assigned[o] >= 0) continue;
        const signed char s = g.nb_same[cd.face][k] ? static_cast<signed char>(-cd.sign) : cd.sign;
        const V3 no = g.faces[o].n * double(s);
        q.push({1.0 - no.dot(ns), o, s});
      }
    }
    charts.push_back(std::move(c));
  }
  return charts;
}

// A chart being parameterized: local vertices, oriented triangles, 2D coordinates.
struct ChartParam {
  std::vector<int> verts;                   // welded id of each local vertex
  std::vector<std::array<int, 3>> tris;     // local vertex ids, chart-oriented (counter-clockwise)
  std::vector<std::array<V2, 3>> local;     // isometric 2D coordinates of each oriented triangle
  std::vector<double> area;                 // 3D area per triangle
  std::vector<V2> uv;                       // current coordinates per local vertex
  std::vector<V2> projection;               // the planar projection (flip-free)
};

ChartParam setupChart(const Geometry& g, const ChartFaces& c, std::vector<int>& local_of /* scratch, -1 */) {
  ChartParam p;
  p.tris.resize(c.faces.size());
  p.local.resize(c.faces.size());
  p.area.resize(c.faces.size());
  for (size_t i = 0; i < c.faces.size(); ++i) {
    const auto& F = g.faces[c.faces[i]];
    std::array<int, 3> w = F.v;
    if (c.sign[i] < 0) std::swap(w[1], w[2]);
    for (int k = 0; k < 3; ++k) {
      int& l = local_of[w[k]];
      if (l < 0) {
        l = int(p.verts.size());
        p.verts.push_back(w[k]);
      }
      p.tris[i][k] = l;
    }
    const V3 a = g.points[w[0]], b = g.points[w[1]], cc = g.points[w[2]];
    const V3 e1 = b - a, e2 = cc - a;
    const double l1 = cv::norm(e1);
    const V3 ex = e1 / l1;
    const double px = e2.dot(ex);
    const double py = cv::norm(e2 - px * ex);
    p.local[i] = {V2(0, 0), V2(l1, 0), V2(px, py)};
    p.area[i] = F.area;
  }
  for (int w : p.verts) local_of[w] = -1;
  return p;
}

// Projects the chart onto the plane of its mean normal (or its seed's, if a face is not
// clearly in front of the mean plane): flip-free since every oriented normal faces it.
void project(const Geometry& g, const ChartFaces& c, ChartParam& p) {
  V3 mean(0, 0, 0);
  for (size_t i = 0; i < c.faces.size(); ++i) mean += g.faces[c.faces[i]].area * c.sign[i] * g.faces[c.faces[i]].n;
  V3 axis = cv::norm(mean) > 0 ? mean / cv::norm(mean) : g.faces[c.faces[0]].n * double(c.sign[0]);
  for (size_t i = 0; i < c.faces.size(); ++i)
    if (c.sign[i] * g.faces[c.faces[i]].n.dot(axis) < 0.05) {
      axis = g.faces[c.faces[0]].n * double(c.sign[0]);
      break;
    }
  // Orthonormal (e1, e2) with e1 x e2 = axis.
  const V3 helper = std::abs(axis[0]) < 0.6 ? V3(1, 0, 0) : V3(0, 1, 0);
  V3 e1 = helper - helper.dot(axis) * axis;
  e1 /= cv::norm(e1);
  const V3 e2 = axis.cross(e1);
  p.projection.resize(p.verts.size());
  for (size_t l = 0; l < p.verts.size(); ++l) {
    const V3& x = g.points[p.verts[l]];
    p.projection[l] = V2(x.dot(e1), x.dot(e2));
  }
  p.uv = p.projection;
}

// LSCM (Levy et al. 2002): least-squares conformal map with the two projection vertices
// farthest apart along the projection's longer axis pinned at their projected positions.
// Per triangle, sqrt(area) * (J00 - J11) and sqrt(area) * (J01 + J10) (J = the 2x2
// Jacobian, linear in the unknown UVs) are the residuals. Returns false (uv unchanged) when
// the solve fails or a triangle flips.
bool lscm(ChartParam& p) {
  const int n = int(p.verts.size());
  const int T = int(p.tris.size());
  if (n < 3) return true;
  int lo = 0, hi = 0;
  {
    V2 a(HUGE_VAL, HUGE_VAL), b(-HUGE_VAL, -HUGE_VAL);
    for (const V2& q : p.projection)
      for (int d = 0; d < 2; ++d) {
        a[d] = std::min(a[d], q[d]);
        b[d] = std::max(b[d], q[d]);
      }
    const int axis = b[0] - a[0] >= b[1] - a[1] ? 0 : 1;
    for (int l = 0; l < n; ++l) {
      if (p.projection[l][axis] < p.projection[lo][axis]) lo = l;
      if (p.projection[l][axis] > p.projection[hi][axis]) hi = l;
    }
    if (lo == hi) return false;
  }
  // Unknown index of (vertex l, coordinate c), -1 for pinned.
  std::vector<int> col(size_t(2 * n), -1);
  int unknowns = 0;
  for (int l = 0; l < n; ++l)
    if (l != lo && l != hi) {
      col[size_t(2 * l)] = unknowns++;
      col[size_t(2 * l + 1)] = unknowns++;
    }
  std::vector<Eigen::Triplet<double>> trip;
  std::vector<double> rhs;
  int row = 0;
  for (int t = 0; t < T; ++t) {
    const V2 x1 = p.local[t][1] - p.local[t][0], x2 = p.local[t][2] - p.local[t][0];
    const double dx = x1[0] * x2[1] - x2[0] * x1[1];
    if (!(std::abs(dx) > 0)) continue;
    const double w = std::sqrt(p.area[t]);
    // Xi = X^-1; J = U Xi with U = [u1 - u0, u2 - u0].
    const double xi00 = x2[1] / dx, xi01 = -x2[0] / dx, xi10 = -x1[1] / dx, xi11 = x1[0] / dx;
    // d J_ij / d u_k,i for corners k = 0, 1, 2: coefficient of (u_k - u_0) terms.
    const double c0[3] = {-(xi00 + xi10), xi00, xi10};  // for J_i0
    const double c1[3] = {-(xi01 + xi11), xi01, xi11};  // for J_i1
    // Row A: J00 - J11 = sum_k c0[k] s_k - c1[k] t_k; Row B: J01 + J10 = sum_k c1[k] s_k + c0[k] t_k.
    double ra = 0, rb = 0;
    for (int k = 0; k < 3; ++k) {
      const int l = p.tris[t][k];
      const double as = w * c0[k], at = -w * c1[k], bs = w * c1[k], bt = w * c0[k];
      const int cs = col[size_t(2 * l)], ct = col[size_t(2 * l + 1)];
      if (cs >= 0) {
        trip.emplace_back(row, cs, as);
        trip.emplace_back(row + 1, cs, bs);
      } else {
        ra -= as * p.projection[l][0];
        rb -= bs * p.projection[l][0];
      }
      if (ct >= 0) {
        trip.emplace_back(row, ct, at);
        trip.emplace_back(row + 1, ct, bt);
      } else {
        ra -= at * p.projection[l][1];
        rb -= bt * p.projection[l][1];
      }
    }
    rhs.push_back(ra);
    rhs.push_back(rb);
    row += 2;
  }
  if (unknowns == 0) return true;
  Eigen::SparseMatrix<double> A(row, unknowns);
  A.setFromTriplets(trip.begin(), trip.end());
  const Eigen::Map<const Eigen::VectorXd> b(rhs.data(), row);
  const Eigen::SparseMatrix<double> AtA = A.transpose() * A;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(AtA);
  if (solver.info() != Eigen::Success) return false;
  const Eigen::VectorXd x = solver.solve(A.transpose() * b);
  std::vector<V2> uv(static_cast<size_t>(n));
  for (int l = 0; l < n; ++l) {
    const int cs = col[size_t(2 * l)];
    uv[size_t(l)] = cs < 0 ? p.projection[size_t(l)] : V2(x[cs], x[cs + 1]);
    if (!std::isfinite(uv[size_t(l)][0]) || !std::isfinite(uv[size_t(l)][1])) return false;
  }
  for (int t = 0; t < T; ++t) {
    const V2 a = uv[size_t(p.tris[t][1])] - uv[size_t(p.tris[t][0])], c = uv[size_t(p.tris[t][2])] - uv[size_t(p.tris[t][0])];
    if (cross2(a, c) <= 0) return false;
  }
  p.uv = std::move(uv);
  return true;
}

// ARAP (Liu et al. 2008): local best rotation per triangle, global cotangent Laplacian solve.
// Returns false (uv unchanged) when the system cannot be factored.
bool arap(ChartParam& p, int iterations) {
  const int n = int(p.verts.size());
  const int T = int(p.tris.size());
  if (iterations <= 0 || n < 3) return true;
  std::vector<std::array<double, 3>> w(T);  // cot of the angle at corner k, weight of edge (k+1, k+2)
  for (int t = 0; t < T; ++t)
    for (int k = 0; k < 3; ++k) {
      const V2 a = p.local[t][(k + 1) % 3] - p.local[t][k], b = p.local[t][(k + 2) % 3] - p.local[t][k];
      const double cr = std::abs(cross2(a, b));
      w[t][k] = std::clamp(a.dot(b) / std::max(cr, 1e-300), -1e6, 1e6);
    }
  // Vertex 0 is pinned at its current position; unknowns are vertices 1..n-1.
  const V2 pin = p.uv[0];
  auto build = [&](Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>& solver) {
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(size_t(T) * 9);
    for (int t = 0; t < T; ++t)
      for (int k = 0; k < 3; ++k) {
        const int i = p.tris[t][(k + 1) % 3], j = p.tris[t][(k + 2) % 3];
        const double wk = w[t][k];
        if (i > 0) trip.emplace_back(i - 1, i - 1, wk);
        if (j > 0) trip.emplace_back(j - 1, j - 1, wk);
        if (i > 0 && j > 0) {
          trip.emplace_back(i - 1, j - 1, -wk);
          trip.emplace_back(j - 1, i - 1, -wk);
        }
      }
    Eigen::SparseMatrix<double> L(n - 1, n - 1);
    L.setFromTriplets(trip.begin(), trip.end());
    solver.compute(L);
    return solver.info() == Eigen::Success;
  };
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  if (!build(solver)) {
    for (auto& wt : w) wt = {1.0, 1.0, 1.0};  // uniform weights: always positive definite on a connected chart
    if (!build(solver)) return false;
  }
  Eigen::VectorXd bu(n - 1), bv(n - 1);
  for (int it = 0; it < iterations; ++it) {
    bu.setZero();
    bv.setZero();
    for (int t = 0; t < T; ++t) {
      // Local step: the rotation closest to S = sum w (u_i - u_j)(x_i - x_j)^T.
      double s00 = 0, s01 = 0, s10 = 0, s11 = 0;
      for (int k = 0; k < 3; ++k) {
        const int a = (k + 1) % 3, b = (k + 2) % 3;
        const V2 du = p.uv[p.tris[t][a]] - p.uv[p.tris[t][b]], dx = p.local[t][a] - p.local[t][b];
        s00 += w[t][k] * du[0] * dx[0];
        s01 += w[t][k] * du[0] * dx[1];
        s10 += w[t][k] * du[1] * dx[0];
        s11 += w[t][k] * du[1] * dx[1];
      }
      const double th = std::atan2(s10 - s01, s00 + s11), c = std::cos(th), s = std::sin(th);
      for (int k = 0; k < 3; ++k) {
        const int a = (k + 1) % 3, b = (k + 2) % 3;
        const int i = p.tris[t][a], j = p.tris[t][b];
        const V2 dx = p.local[t][a] - p.local[t][b];
        const V2 r(c * dx[0] - s * dx[1], s * dx[0] + c * dx[1]);
        const double wk = w[t][k];
        if (i > 0) {
          bu[i - 1] += wk * r[0];
          bv[i - 1] += wk * r[1];
          if (j == 0) {
            bu[i - 1] += wk * pin[0];
            bv[i - 1] += wk * pin[1];
          }
        }
        if (j > 0) {
          bu[j - 1] -= wk * r[0];
          bv[j - 1] -= wk * r[1];
          if (i == 0) {
            bu[j - 1] += wk * pin[0];
            bv[j - 1] += wk * pin[1];
          }
        }
      }
    }
    const Eigen::VectorXd u = solver.solve(bu), v = solver.solve(bv);
    bool ok = true;
    for (int l = 0; l < n - 1; ++l) ok = ok && std::isfinite(u[l]) && std::isfinite(v[l]);
    if (!ok) return false;
    for (int l = 1; l < n; ++l) p.uv[l] = V2(u[l - 1], v[l - 1]);
  }
  return true;
}

// Distortion of chart coordinates `uv` scaled by `scale` (3D length -> target units).
struct Quality {
  double area_uv = 0, area_3d = 0;
  double angle = 0, angle_max = 0, area = 0, area_max = 0, stretch_max = 1;
  int flipped = 0;
};

Quality evaluate(const ChartParam& p, const std::vector<V2>& uv, double scale) {
  Quality q;
  for (size_t t = 0; t < p.tris.size(); ++t) {
    const auto& x = p.local[t];
    const V2 u0 = uv[p.tris[t][0]] * scale, u1 = uv[p.tris[t][1]] * scale, u2 = uv[p.tris[t][2]] * scale;
    const uv_detail::Sv sv = uv_detail::jacobianSv(x[1] - x[0], x[2] - x[0], u1 - u0, u2 - u0);
    const double a = p.area[t];
    q.area_3d += a;
    q.area_uv += 0.5 * cross2(u1 - u0, u2 - u0);
    if (sv.det <= 0) {
      ++q.flipped;
      q.angle_max = q.area_max = q.stretch_max = HUGE_VAL;
      q.angle += a * 10;
      q.area += a * 10;
      continue;
    }
    const double ang = std::log(sv.s1 / sv.s2), ar = std::abs(std::log(sv.s1 * sv.s2));
    q.angle += a * ang;
    q.area += a * ar;
    q.angle_max = std::max(q.angle_max, ang);
    q.area_max = std::max(q.area_max, ar);
    q.stretch_max = std::max({q.stretch_max, sv.s1, 1.0 / sv.s2});
  }
  if (q.area_3d > 0) {
    q.angle /= q.area_3d;
    q.area /= q.area_3d;
  }
  return q;
}

// True when two of the chart's triangles cover a common texel centre (coordinates in texels).
bool selfOverlaps(const ChartParam& p, const std::vector<V2>& uv, double scale) {
  double minx = HUGE_VAL, miny = HUGE_VAL, maxx = -HUGE_VAL, maxy = -HUGE_VAL;
  for (const V2& q : uv) {
    minx = std::min(minx, q[0] * scale);
    miny = std::min(miny, q[1] * scale);
    maxx = std::max(maxx, q[0] * scale);
    maxy = std::max(maxy, q[1] * scale);
  }
  const double W = std::ceil(maxx - minx) + 1, H = std::ceil(maxy - miny) + 1;
  if (W * H > 16e6) return false;  // too large to check cheaply; flips and distortion still apply
  cv::Mat1b count(int(H), int(W), uchar(0));
  bool overlap = false;
  for (size_t t = 0; t < p.tris.size() && !overlap; ++t) {
    std::array<V2, 3> tri;
    for (int k = 0; k < 3; ++k) tri[k] = uv[p.tris[t][k]] * scale - V2(minx, miny);
    uv_detail::forEachTexel(tri, int(W), int(H), 1e-4, [&](int x, int y) {
      uchar& c = count(y, x);
      if (c) overlap = true;
      c = 1;
    });
  }
  return overlap;
}

// Splits a chart's faces in two across the longer axis of its projection, then into
// connected pieces (edge adjacency inside each half).
std::vector<ChartFaces> bisect(const Geometry& g, const ChartFaces& c, const ChartParam& p,
                               std::vector<int>& mark /* scratch per face, -1 */) {
  const size_t m = c.faces.size();
  std::vector<V2> cen(m);
  V2 lo(HUGE_VAL, HUGE_VAL), hi(-HUGE_VAL, -HUGE_VAL);
  for (size_t i = 0; i < m; ++i) {
    cen[i] = (p.projection[p.tris[i][0]] + p.projection[p.tris[i][1]] + p.projection[p.tris[i][2]]) / 3.0;
    for (int d = 0; d < 2; ++d) {
      lo[d] = std::min(lo[d], cen[i][d]);
      hi[d] = std::max(hi[d], cen[i][d]);
    }
  }
  const int axis = hi[0] - lo[0] >= hi[1] - lo[1] ? 0 : 1;
  std::vector<size_t> idx(m);
  std::iota(idx.begin(), idx.end(), 0);
  std::nth_element(idx.begin(), idx.begin() + m / 2, idx.end(),
                   [&](size_t a, size_t b) { return cen[a][axis] < cen[b][axis] || (cen[a][axis] == cen[b][axis] && a < b); });
  std::vector<int> half(m, 0);
  for (size_t r = m / 2; r < m; ++r) half[idx[r]] = 1;
  // mark[face] = position in c.faces + 1 half encoded; pieces by flood fill.
  for (size_t i = 0; i < m; ++i) mark[c.faces[i]] = int(i);
  std::vector<ChartFaces> out;
  std::vector<char> done(m, 0);
  for (size_t s = 0; s < m; ++s) {
    if (done[s]) continue;
    ChartFaces piece;
    piece.part = c.part;
    piece.splits = c.splits + 1;
    std::vector<size_t> stack{s};
    done[s] = 1;
    while (!stack.empty()) {
      const size_t i = stack.back();
      stack.pop_back();
      piece.faces.push_back(c.faces[i]);
      piece.sign.push_back(c.sign[i]);
      for (int k = 0; k < 3; ++k) {
        const int o = g.nb[c.faces[i]][k];
        if (o < 0 || mark[o] < 0) continue;
        const size_t j = size_t(mark[o]);
        if (done[j] || half[j] != half[i]) continue;
        done[j] = 1;
        stack.push_back(j);
      }
    }
    out.push_back(std::move(piece));
  }
  for (int f : c.faces) mark[f] = -1;
  return out;
}

struct DoneChart {
  ChartFaces faces;
  ChartParam param;
  Quality quality;
  double scale = 1;  // 3D units -> texels
  double rotation = 0;
  double up_error = 0, inlier_fraction = 0;
  bool mirrored = false;  // u negated after the rotation (part_mirror)
};

// Rotation (radians) that maps the chart's per-face up (or forward) directions to +v.
void orient(const Geometry& g, DoneChart& d, const UvChartOptions& o, Rng& rng) {
  const auto& c = d.faces;
  const auto& p = d.param;
  const size_t m = c.faces.size();
  const V3 up = o.up / cv::norm(o.up);
  const V3 f0 = o.forwardDirection();
  V3 fwd = f0 - f0.dot(up) * up;
  fwd /= cv::norm(fwd);
  const double cos_fallback = std::cos(rad(o.up_fallback_deg));
  std::vector<double> phi(m), wgt(m);
  for (size_t i = 0; i < m; ++i) {
    const auto& F = g.faces[c.faces[i]];
    std::array<int, 3> w = F.v;
    if (c.sign[i] < 0) std::swap(w[1], w[2]);
    const V3 n = F.n * double(c.sign[i]);
    const bool use_fwd = std::abs(n.dot(up)) > cos_fallback;
    const V3 dir = use_fwd ? fwd : up;
    V3 t = dir - dir.dot(n) * n;  // projected into the face plane
    const double tl = cv::norm(t);
    wgt[i] = tl > 1e-9 ? F.area : 0.0;
    if (wgt[i] == 0) continue;
    t /= tl;
    // 3D direction -> the triangle's isometric frame -> UV through the Jacobian.
    const V3 ex = (g.points[w[1]] - g.points[w[0]]) / cv::norm(g.points[w[1]] - g.points[w[0]]);
    const V3 ey = n.cross(ex);
    const V2 xl(t.dot(ex), t.dot(ey));
    const auto& x = p.local[i];
    const V2 u0 = p.uv[p.tris[i][0]], u1 = p.uv[p.tris[i][1]], u2 = p.uv[p.tris[i][2]];
    const V2 du = uv_detail::applyJacobian(x[1] - x[0], x[2] - x[0], u1 - u0, u2 - u0, xl);
    // A per-part texture rotation puts +v that angle counter-clockwise from the mapped direction.
    const std::vector<double>& extra = use_fwd ? o.part_forward_rotation_deg : o.part_rotation_deg;
    // On a mirrored chart the rotation is meant as seen from the other side: negated here.
    const double a = ((c.part >= 0 && size_t(c.part) < extra.size()) ? rad(extra[size_t(c.part)]) : 0.0) *
                     (d.mirrored ? -1.0 : 1.0);
    phi[i] = kPi / 2 - std::atan2(du[1], du[0]) - a;
  }
  const double total = std::accumulate(wgt.begin(), wgt.end(), 0.0);
  d.rotation = 0;
  if (!(total > 0)) return;
  const double thr = rad(o.ransac_inlier_deg);
  std::vector<double> cdf(m);
  std::partial_sum(wgt.begin(), wgt.end(), cdf.begin());
  double best_score = -1, best = 0;
  auto score = [&](double h) {
    double s = 0;
    for (size_t i = 0; i < m; ++i)
      if (wgt[i] > 0 && std::abs(wrapAngle(phi[i] - h)) <= thr) s += wgt[i];
    return s;
  };
  for (int it = 0; it < o.ransac_iterations; ++it) {
    const double r = rng.uniformDouble() * total;
    size_t i = size_t(std::upper_bound(cdf.begin(), cdf.end(), r) - cdf.begin());
    i = std::min(i, m - 1);
    while (wgt[i] == 0 && i > 0) --i;
    const double s = score(phi[i]);
    if (s > best_score) {
      best_score = s;
      best = phi[i];
    }
  }
  // Refine: area-weighted circular mean of the inliers' offsets (twice, the set may change).
  for (int rep = 0; rep < 2; ++rep) {
    double sx = 0, sy = 0;
    for (size_t i = 0; i < m; ++i) {
      const double dlt = wrapAngle(phi[i] - best);
      if (wgt[i] > 0 && std::abs(dlt) <= thr) {
        sx += wgt[i] * std::cos(dlt);
        sy += wgt[i] * std::sin(dlt);
      }
    }
    if (sx != 0 || sy != 0) best = wrapAngle(best + std::atan2(sy, sx));
  }
  double in_area = 0, err = 0;
  for (size_t i = 0; i < m; ++i) {
    const double dlt = std::abs(wrapAngle(phi[i] - best));
    if (wgt[i] > 0 && dlt <= thr) {
      in_area += wgt[i];
      err += wgt[i] * dlt;
    }
  }
  d.rotation = best;
  d.inlier_fraction = in_area / total;
  d.up_error = in_area > 0 ? err / in_area : 0;
}

// Skyline bottom-left packing of rectangles (w, h) into a strip of width W; returns
// positions and the used height.
int skylinePack(const std::vector<std::pair<int, int>>& rects, const std::vector<size_t>& order, int W,
                std::vector<std::pair<int, int>>& pos) {
  struct Seg {
    int x, y, w;
  };
  std::vector<Seg> sky{{0, 0, W}};
  pos.assign(rects.size(), {0, 0});
  int used = 0;
  for (size_t r : order) {
    const int w = rects[r].first, h = rects[r].second;
    int best_i = -1, best_y = 0, best_top = 0, best_x = 0;
    for (size_t i = 0; i < sky.size(); ++i) {
      const int x = sky[i].x;
      if (x + w > W) break;
      int y = 0, covered = 0;
      for (size_t j = i; j < sky.size() && covered < w; ++j) {
        y = std::max(y, sky[j].y);
        covered = sky[j].x + sky[j].w - x;
      }
      const int top = y + h;
      if (best_i < 0 || top < best_top || (top == best_top && x < best_x)) {
        best_i = int(i);
        best_y = y;
        best_top = top;
        best_x = x;
      }
    }
    RETEX_CHECK(best_i >= 0, "skyline packing: rectangle {}x{} wider than the atlas ({})", w, h, W);
    pos[r] = {best_x, best_y};
    used = std::max(used, best_top);
    // Replace the covered span [x, x+w) by one segment at best_top.
    std::vector<Seg> next;
    next.reserve(sky.size() + 2);
    for (const Seg& s : sky) {
      const int s0 = s.x, s1 = s.x + s.w;
      if (s1 <= best_x || s0 >= best_x + w) {
        next.push_back(s);
        continue;
      }
      if (s0 < best_x) next.push_back({s0, s.y, best_x - s0});
      if (s0 <= best_x) next.push_back({best_x, best_top, w});
      if (s1 > best_x + w) next.push_back({best_x + w, s.y, s1 - best_x - w});
    }
    // Merge equal-height neighbours.
    sky.clear();
    for (const Seg& s : next) {
      if (!sky.empty() && sky.back().y == s.y && sky.back().x + sky.back().w == s.x)
        sky.back().w += s.w;
      else
        sky.push_back(s);
    }
  }
  return used;
}

}  // namespace

void UvChartOptions::check() const {
  RETEX_CHECK_ARG(std::isfinite(texels_per_unit) && texels_per_unit >= 0, "texels_per_unit",
                  "texels per unit must be > 0 (or 0 for automatic), got {}", texels_per_unit);
  RETEX_CHECK_ARG(auto_atlas_size >= 16 && auto_atlas_size <= 16384, "auto_atlas_size",
                  "auto atlas size must be 16..16384, got {}", auto_atlas_size);
  RETEX_CHECK_ARG(finite3(up) && cv::norm(up) > 1e-12, "up", "up must be a finite non-zero vector");
  RETEX_CHECK_ARG(finite3(forward), "forward", "forward must be a finite vector (or 0 for automatic)");
  for (double r : part_rotation_deg)
    RETEX_CHECK_ARG(std::isfinite(r), "part_rotation_deg", "every part's texture rotation must be finite");
  for (double r : part_forward_rotation_deg)
    RETEX_CHECK_ARG(std::isfinite(r), "part_forward_rotation_deg", "every part's texture rotation must be finite");
  const V3 fw = forwardDirection();
  RETEX_CHECK_ARG(cv::norm(up.cross(fw)) / (cv::norm(up) * cv::norm(fw)) > std::sin(rad(10)), "forward",
                  "forward must not be (nearly) parallel to up");
  RETEX_CHECK_ARG(angle_limit_deg >= 1 && angle_limit_deg <= 89, "angle_limit_deg",
                  "angle limit must be 1..89 degrees, got {}", angle_limit_deg);
  RETEX_CHECK_ARG(up_fallback_deg >= 0 && up_fallback_deg <= 60, "up_fallback_deg",
                  "up fallback angle must be 0..60 degrees, got {}", up_fallback_deg);
  RETEX_CHECK_ARG(ransac_inlier_deg > 0 && ransac_inlier_deg <= 90, "ransac_inlier_deg",
                  "RANSAC inlier threshold must be in (0, 90] degrees, got {}", ransac_inlier_deg);
  RETEX_CHECK_ARG(ransac_iterations >= 1, "ransac_iterations", "RANSAC iterations must be >= 1");
  RETEX_CHECK_ARG(arap_iterations >= 0 && arap_iterations <= 1000, "arap_iterations",
                  "ARAP iterations must be 0..1000, got {}", arap_iterations);
  RETEX_CHECK_ARG(max_angle_distortion > 0, "max_angle_distortion", "must be > 0");
  RETEX_CHECK_ARG(max_area_distortion > 0, "max_area_distortion", "must be > 0");
  RETEX_CHECK_ARG(margin >= 0 && margin <= 64, "margin", "margin must be 0..64 texels, got {}", margin);
  RETEX_CHECK_ARG(max_atlas_size >= 16 && max_atlas_size <= 65536, "max_atlas_size",
                  "max atlas size must be 16..65536, got {}", max_atlas_size);
  RETEX_CHECK_ARG(std::isfinite(degenerate_area) && degenerate_area >= 0, "degenerate_area", "must be >= 0");
}

cv::Vec3d UvChartOptions::forwardDirection() const {
  if (cv::norm(forward) > 1e-12) return forward;
  const double ul = cv::norm(up);
  const bool up_is_z = ul > 0 && std::abs(up[2]) / ul > std::cos(rad(10));
  return up_is_z ? V3(0, -1, 0) : V3(0, 0, 1);
}

double UvAtlas::meanAngleDistortion() const {
  double s = 0, a = 0;
  for (const auto& c : charts) {
    s += c.area_3d * c.angle_distortion;
    a += c.area_3d;
  }
  return a > 0 ? s / a : 0;
}

double UvAtlas::meanAreaDistortion() const {
  double s = 0, a = 0;
  for (const auto& c : charts) {
    s += c.area_3d * c.area_distortion;
    a += c.area_3d;
  }
  return a > 0 ? s / a : 0;
}

int UvAtlas::flippedFaces() const {
  int n = 0;
  for (const auto& c : charts) n += c.flipped;
  return n;
}

UvAtlas computeUvCharts(io::Mesh& mesh, const UvChartOptions& o) {
  o.check();
  RETEX_CHECK_INPUT(mesh.faceCount() > 0, "mesh", "mesh has no faces");
  UvAtlas atlas;
  Stopwatch sw;
  const Geometry g = buildGeometry(mesh, o.degenerate_area);
  RETEX_CHECK_INPUT(g.total_area > 0, "mesh", "mesh has no face with a non-zero area");
  const size_t F = g.faces.size();
  atlas.texels_per_unit =
      o.texels_per_unit > 0 ? o.texels_per_unit : 0.7 * o.auto_atlas_size / std::sqrt(g.total_area);
  double tpu = atlas.texels_per_unit;

  // 1. Segment each part.
  std::vector<std::vector<int>> part_faces(size_t(mesh.partCount()));
  for (size_t f = 0; f < F; ++f) {
    if (g.faces[f].degenerate) {
      ++atlas.degenerate_faces;
      continue;
    }
    const int part = g.faces[f].part;
    if (part >= 0 && part < mesh.partCount()) part_faces[size_t(part)].push_back(int(f));
  }
  const auto counts = mesh.partFaceCounts();
  for (int pi = 0; pi < mesh.partCount(); ++pi)
    if (counts[size_t(pi)] == 0) atlas.empty_parts.push_back(pi);
  std::vector<int> scratch_face(F, -1);
  std::vector<ChartFaces> work;
  for (const auto& pf : part_faces) {
    auto charts = segment(g, pf, o.angle_limit_deg, scratch_face);
    for (auto& c : charts) work.push_back(std::move(c));
  }
  std::fill(scratch_face.begin(), scratch_face.end(), -1);
  atlas.timings_ms["segment"] = sw.ms();

  // 2. Parameterize, split what fails, 3. scale to texels.
  sw.reset();
  std::vector<int> local_of(g.points.size(), -1);
  std::vector<DoneChart> done;
  std::reverse(work.begin(), work.end());  // process in segmentation order (pop from the back)
  size_t splits = 0;
  while (!work.empty()) {
    ChartFaces c = std::move(work.back());
    work.pop_back();
    DoneChart d;
    d.param = setupChart(g, c, local_of);
    project(g, c, d.param);
    auto accept = [&](const std::vector<V2>& uv, Quality& q, double& scale) {
      Quality q1 = evaluate(d.param, uv, 1.0);
      scale = q1.area_uv > 0 ? std::sqrt(q1.area_3d / q1.area_uv) : 1.0;
      q = evaluate(d.param, uv, scale);
      if (q.flipped > 0) return false;
      if (q.angle > o.max_angle_distortion || q.area > o.max_area_distortion) return false;
      if (o.check_overlap && c.faces.size() > 1 && selfOverlaps(d.param, uv, scale * tpu)) return false;
      return true;
    };
    // Candidates in order until one passes: ARAP from the chosen start (LSCM or the
    // projection), ARAP from the other start, the bare projection.
    bool ok = false;
    const bool lscm_first = o.init == UvChartOptions::Init::lscm;
    for (const bool use_lscm : {lscm_first, !lscm_first}) {
      d.param.uv = d.param.projection;
      if (use_lscm && !lscm(d.param)) continue;  // LSCM flipped a triangle
      const std::vector<V2> start = d.param.uv;
      if (!arap(d.param, o.arap_iterations)) d.param.uv = start;
      if ((ok = accept(d.param.uv, d.quality, d.scale))) break;
    }
    if (!ok && o.arap_iterations > 0) {
      d.param.uv = d.param.projection;
      ok = accept(d.param.uv, d.quality, d.scale);
    }
    if (!ok && c.faces.size() > 1) {
      auto pieces = bisect(g, c, d.param, scratch_face);
      ++splits;
      for (auto it = pieces.rbegin(); it != pieces.rend(); ++it) work.push_back(std::move(*it));
      continue;
    }
    // Scale to texels: chart UV area = 3D area * tpu^2.
    for (V2& q : d.param.uv) q *= d.scale * tpu;
    d.faces = std::move(c);
    done.push_back(std::move(d));
  }
  atlas.timings_ms["parameterize"] = sw.ms();
  log().debug("uv: {} charts ({} splits), {} degenerate faces", done.size(), splits, atlas.degenerate_faces);

  // 4. Orient each chart.
  sw.reset();
  Rng rng(o.seed);
  for (auto& d : done) {
    const int part = d.faces.part;
    d.mirrored = part >= 0 && size_t(part) < o.part_mirror.size() && o.part_mirror[size_t(part)] != 0;
    orient(g, d, o, rng);
    const double c = std::cos(d.rotation), s = std::sin(d.rotation);
    const double m = d.mirrored ? -1.0 : 1.0;
    for (V2& q : d.param.uv) q = V2(m * (c * q[0] - s * q[1]), s * q[0] + c * q[1]);
  }
  atlas.timings_ms["orient"] = sw.ms();

  // 5. Pack bounding rectangles (margin on the right/top of each, plus the border).
  sw.reset();
  const int m = o.margin;
  std::vector<std::pair<int, int>> rects(done.size());
  std::vector<V2> lo(done.size());
  std::vector<std::pair<int, int>> best_pos;
  int best_w = 0, best_h = 0;
  // With an automatic texel scale, the charts are rescaled (margins are not) until the atlas
  // side is within [0.9, 1.05] of auto_atlas_size: packing waste is only known after packing.
  for (int attempt = 0; attempt < 8; ++attempt) {
    double rect_area = 0;
    int max_w = 1;
    for (size_t i = 0; i < done.size(); ++i) {
      V2 a(HUGE_VAL, HUGE_VAL), b(-HUGE_VAL, -HUGE_VAL);
      for (const V2& q : done[i].param.uv)
        for (int k = 0; k < 2; ++k) {
          a[k] = std::min(a[k], q[k]);
          b[k] = std::max(b[k], q[k]);
        }
      lo[i] = a;
      // Extents a hair over an integer (rounding) do not get a whole extra texel column.
      const double wd = std::ceil(b[0] - a[0] - 1e-3), ht = std::ceil(b[1] - a[1] - 1e-3);
      RETEX_CHECK_ARG(wd + 2 * m <= o.max_atlas_size && ht + 2 * m <= o.max_atlas_size, "texels_per_unit",
                      "a chart would be {}x{} texels, more than max_atlas_size {}; lower texels per unit", wd, ht,
                      o.max_atlas_size);
      rects[i] = {std::max(1, int(wd)) + m, std::max(1, int(ht)) + m};
      rect_area += double(rects[i].first) * rects[i].second;
      max_w = std::max(max_w, rects[i].first);
    }
    RETEX_CHECK_ARG(std::sqrt(rect_area) <= 1.5 * o.max_atlas_size, "texels_per_unit",
                    "the atlas would need about {:.0f}² texels, more than max_atlas_size {}; lower texels per unit",
                    std::sqrt(rect_area), o.max_atlas_size);
    std::vector<size_t> order(done.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return rects[a].second != rects[b].second ? rects[a].second > rects[b].second : rects[a].first > rects[b].first;
    });
    std::vector<std::pair<int, int>> pos;
    best_w = best_h = 0;
    const int w0 = std::max(max_w, int(std::ceil(std::sqrt(rect_area))));
    for (int k = 0; k < 16; ++k) {
      const int inner_w = int(std::ceil(w0 * (1.0 + 0.05 * k)));
      const int inner_h = skylinePack(rects, order, inner_w, pos);
      // Trim the width to what is used.
      int used_w = 0;
      for (size_t i = 0; i < rects.size(); ++i) used_w = std::max(used_w, pos[i].first + rects[i].first);
      const int W = m + std::max(used_w, 1), H = m + std::max(inner_h, 1);
      const bool better = best_w == 0 || std::max(W, H) < std::max(best_w, best_h) ||
                          (std::max(W, H) == std::max(best_w, best_h) && double(W) * H < double(best_w) * best_h);
      if (better) {
        best_w = W;
        best_h = H;
        best_pos = pos;
      }
      if (inner_h <= inner_w) break;  // wide enough: wider strips only get emptier
    }
    const double side = std::max(best_w, best_h), target = o.auto_atlas_size;
    if (o.texels_per_unit > 0 || attempt == 7 || (side <= 1.05 * target && side >= 0.9 * target)) break;
    const double f = std::clamp(target / side, 0.25, 4.0);
    for (auto& d : done)
      for (V2& q : d.param.uv) q *= f;
    tpu *= f;
  }
  atlas.texels_per_unit = tpu;
  RETEX_CHECK_ARG(best_w <= o.max_atlas_size && best_h <= o.max_atlas_size, "texels_per_unit",
                  "the atlas would be {}x{} texels, more than max_atlas_size {}; lower texels per unit", best_w,
                  best_h, o.max_atlas_size);
  atlas.width = best_w;
  atlas.height = best_h;
  for (size_t i = 0; i < done.size(); ++i) {
    const V2 off = V2(m + best_pos[i].first, m + best_pos[i].second) - lo[i];
    for (V2& q : done[i].param.uv) q += off;
  }
  atlas.timings_ms["pack"] = sw.ms();

  // Write per-corner UVs and the report.
  sw.reset();
  auto& tri = mesh.tri;
  atlas.face_chart.assign(F, -1);
  atlas.face_orientation.assign(F, 0);
  std::vector<V2> any_uv(g.points.size(), V2(-1, -1));
  double uv_area = 0;
  for (size_t ci = 0; ci < done.size(); ++ci) {
    auto& d = done[ci];
    const auto& c = d.faces;
    for (size_t i = 0; i < c.faces.size(); ++i) {
      const int f = c.faces[i];
      atlas.face_chart[size_t(f)] = int(ci);
      atlas.face_orientation[size_t(f)] = c.sign[i];
      const auto& Fg = g.faces[size_t(f)];
      // tris[i] lists the local vertices in chart order; map back to the stored corners.
      std::array<int, 3> w = Fg.v;
      if (c.sign[i] < 0) std::swap(w[1], w[2]);
      for (int k = 0; k < 3; ++k) {
        const V2 q = d.param.uv[d.param.tris[i][k]];
        any_uv[w[k]] = q;
        for (int s = 0; s < 3; ++s)
          if (Fg.v[s] == w[k])
            tri.set_texcoord2D(Fg.h[s], OpenMesh::Vec2f(float(std::clamp(q[0] / atlas.width, 0.0, 1.0)),
                                                         float(std::clamp(q[1] / atlas.height, 0.0, 1.0))));
      }
    }
    UvChart r;
    r.part = c.part;
    r.faces = int(c.faces.size());
    r.splits = c.splits;
    std::vector<V2> unmirrored = d.param.uv;  // the quality figures are those of the chart before its mirroring
    if (d.mirrored)
      for (V2& q : unmirrored) q[0] = -q[0];
    const Quality q = evaluate(d.param, unmirrored, 1.0 / tpu);
    r.area_3d = q.area_3d;
    r.area_uv = q.area_uv * tpu * tpu;
    r.angle_distortion = q.angle;
    r.angle_distortion_max = q.angle_max;
    r.area_distortion = q.area;
    r.area_distortion_max = q.area_max;
    r.stretch_max = q.stretch_max;
    r.flipped = q.flipped;
    r.rotation_deg = deg(d.rotation);
    r.mirrored = d.mirrored;
    r.up_error_deg = deg(d.up_error);
    r.inlier_area_fraction = d.inlier_fraction;
    r.x = m + best_pos[ci].first;
    r.y = m + best_pos[ci].second;
    r.width = rects[ci].first - m;
    r.height = rects[ci].second - m;
    uv_area += r.area_uv;
    atlas.charts.push_back(r);
  }
  for (size_t f = 0; f < F; ++f) {
    if (atlas.face_chart[f] >= 0) continue;
    const auto& Fg = g.faces[f];
    V2 q(0, 0);
    for (int k = 0; k < 3; ++k)
      if (any_uv[Fg.v[k]][0] >= 0) {
        q = any_uv[Fg.v[k]];
        break;
      }
    for (int k = 0; k < 3; ++k)
      tri.set_texcoord2D(Fg.h[k], OpenMesh::Vec2f(float(q[0] / atlas.width), float(q[1] / atlas.height)));
  }
  mesh.has_uvs = true;
  atlas.fill = uv_area / (double(atlas.width) * atlas.height);
  atlas.timings_ms["write"] = sw.ms();
  return atlas;
}

std::vector<FaceDistortion> faceDistortions(const io::Mesh& mesh, int atlas_width, int atlas_height,
                                            double texels_per_unit) {
  const auto& tri = mesh.tri;
  std::vector<FaceDistortion> out(tri.n_faces());
  for (auto f : tri.faces()) {
    std::array<V3, 3> p;
    std::array<V2, 3> u;
    int k = 0;
    for (auto h : tri.fh_range(f)) {
      if (k >= 3) break;
      const auto& x = tri.point(tri.to_vertex_handle(h));
      const auto& t = tri.texcoord2D(h);
      p[k] = V3(x[0], x[1], x[2]);
      u[k] = V2(double(t[0]) * atlas_width / texels_per_unit, double(t[1]) * atlas_height / texels_per_unit);
      ++k;
    }
    const V3 e1 = p[1] - p[0], e2 = p[2] - p[0];
    const double l1 = cv::norm(e1);
    if (l1 == 0) continue;
    const V3 ex = e1 / l1;
    const double px = e2.dot(ex), py = cv::norm(e2 - px * ex);
    if (!(py > 0)) continue;
    const uv_detail::Sv sv = uv_detail::jacobianSv(V2(l1, 0), V2(px, py), u[1] - u[0], u[2] - u[0]);
    out[size_t(f.idx())] = {sv.s1, sv.s2, sv.det > 0 ? 1 : sv.det < 0 ? -1 : 0};
  }
  return out;
}

cv::Mat uvLayoutImage(const io::Mesh& mesh, const UvAtlas& atlas, int max_side) {
  RETEX_CHECK_ARG(max_side >= 1, "max_side", "must be >= 1");
  const double s = std::min(1.0, double(max_side) / std::max(atlas.width, atlas.height));
  const int W = std::max(1, int(std::round(atlas.width * s))), H = std::max(1, int(std::round(atlas.height * s)));
  cv::Mat3f img(H, W, cv::Vec3f(0.08f, 0.08f, 0.1f));
  const auto& tri = mesh.tri;
  auto tint = [](int c) {
    const std::uint64_t h = mix64(std::uint64_t(c) + 1);
    return cv::Vec3f(0.35f + 0.6f * float(h & 0xff) / 255.f, 0.35f + 0.6f * float((h >> 8) & 0xff) / 255.f,
                     0.35f + 0.6f * float((h >> 16) & 0xff) / 255.f);
  };
  for (auto f : tri.faces()) {
    const int c = f.idx() < int(atlas.face_chart.size()) ? atlas.face_chart[size_t(f.idx())] : -1;
    if (c < 0) continue;
    std::array<V2, 3> t;
    int k = 0;
    for (auto h : tri.fh_range(f)) {
      if (k >= 3) break;
      const auto& uv = tri.texcoord2D(h);
      t[k++] = V2(uv[0] * W, (1.0 - uv[1]) * H);  // image rows go down
    }
    const cv::Vec3f col = tint(c);
    uv_detail::forEachTexel(t, W, H, 0.0, [&](int x, int y) { img(y, x) = col; });
    for (int e = 0; e < 3; ++e) {
      const V2 a = t[e], b = t[(e + 1) % 3];
      const int steps = std::max(1, int(std::ceil(cv::norm(b - a))));
      for (int i = 0; i <= steps; ++i) {
        const V2 q = a + (b - a) * (double(i) / steps);
        const int x = std::clamp(int(q[0]), 0, W - 1), y = std::clamp(int(q[1]), 0, H - 1);
        img(y, x) = col * 0.6f;
      }
    }
  }
  return img;
}

}  // namespace retex::geom
