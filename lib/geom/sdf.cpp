#include "geom/sdf.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>
#include <tuple>

#include "core/error.h"

namespace retex::geom {

void SdfOptions::check() const {
  RETEX_CHECK_ARG(std::isfinite(cone_angle_deg) && cone_angle_deg > 0 && cone_angle_deg < 180, "cone_angle_deg",
                  "cone_angle_deg must be in (0, 180), got {}", cone_angle_deg);
  RETEX_CHECK_ARG(rays >= 1 && rays <= 1024, "rays", "rays must be in [1, 1024], got {}", rays);
  RETEX_CHECK_ARG(std::isfinite(outlier_deviations) && outlier_deviations > 0, "outlier_deviations",
                  "outlier_deviations must be > 0, got {}", outlier_deviations);
  RETEX_CHECK_ARG(max_rays_per_launch >= 1024, "max_rays_per_launch", "max_rays_per_launch must be >= 1024, got {}",
                  max_rays_per_launch);
  bvh.check();
}

namespace detail {

void sdfCone(const SdfOptions& o, std::vector<double>& dirs, std::vector<double>& theta, std::vector<double>& weight) {
  const double pi = 3.14159265358979323846;
  const double h = o.cone_angle_deg * pi / 360.0;
  const double golden = pi * (3.0 - std::sqrt(5.0));
  dirs.assign(size_t(o.rays) * 3, 0);
  theta.assign(size_t(o.rays), 0);
  weight.assign(size_t(o.rays), 1);
  for (int i = 0; i < o.rays; ++i) {
    const bool paper = o.sampling == SdfSampling::paper;
    const double r = paper ? std::sqrt((i + 0.5) / o.rays) : double(i) / o.rays, phi = i * golden;
    double x = std::sin(h) * r * std::cos(phi), y = std::sin(h) * r * std::sin(phi), z = std::cos(h);
    const double len = std::sqrt(x * x + y * y + z * z);
    dirs[size_t(i) * 3] = x / len, dirs[size_t(i) * 3 + 1] = y / len, dirs[size_t(i) * 3 + 2] = z / len;
    theta[size_t(i)] = std::atan(r * std::tan(h));
    if (paper) weight[size_t(i)] = 1.0 / std::max(theta[size_t(i)], 1e-6);
  }
}

double robustSdf(std::vector<double> dist, const std::vector<double>& weights, double deviations, bool mad) {
  const size_t n = dist.size();
  if (n == 0) return -1;
  if (n == 1) return dist[0];
  auto medianOf = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t m = v.size();
    return m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
  };
  const double median = medianOf(dist);
  double limit;
  if (mad) {
    std::vector<double> dev(n);
    for (size_t i = 0; i < n; ++i) dev[i] = std::abs(dist[i] - median);
    limit = 1.5 * medianOf(dev);
  } else {
    const double mean = std::accumulate(dist.begin(), dist.end(), 0.0) / double(n);
    double var = 0;
    for (double d : dist) var += (d - mean) * (d - mean);
    limit = deviations * std::sqrt(var / double(n));
  }
  double sw = 0, s = 0;
  for (size_t i = 0; i < n; ++i) {
    if (std::abs(dist[i] - median) > limit) continue;
    sw += weights[i];
    s += weights[i] * dist[i];
  }
  return sw > 0 && s > 0 ? s / sw : median;
}

std::vector<FaceEdge> weldedFaceEdges(const io::Mesh& mesh, bool weld) {
  const auto& tri = mesh.tri;
  const size_t nv = mesh.vertexCount();
  // Canonical vertex ids: equal positions share one.
  std::vector<int> order(nv), canon(nv);
  std::iota(order.begin(), order.end(), 0);
  auto pos = [&](int v) { return tri.point(io::TriMesh::VertexHandle(v)); };
  auto less = [&](int x, int y) {
    const auto &p = pos(x), &q = pos(y);
    return std::tie(p[0], p[1], p[2]) < std::tie(q[0], q[1], q[2]);
  };
  if (weld) {
    std::sort(order.begin(), order.end(), less);
    for (size_t i = 0; i < nv; ++i)
      canon[size_t(order[i])] = i > 0 && !less(order[i - 1], order[i]) ? canon[size_t(order[i - 1])] : order[i];
  } else {
    canon = order;
  }
  struct Entry {
    int lo, hi, face, h;
  };
  std::vector<Entry> entries;
  entries.reserve(mesh.faceCount() * 3);
  for (auto f : tri.faces())
    for (auto h : tri.fh_range(f)) {
      const int u = canon[size_t(tri.from_vertex_handle(h).idx())], v = canon[size_t(tri.to_vertex_handle(h).idx())];
      if (u == v) continue;
      entries.push_back({std::min(u, v), std::max(u, v), f.idx(), h.idx()});
    }
  std::sort(entries.begin(), entries.end(), [](const Entry& x, const Entry& y) {
    return std::tie(x.lo, x.hi, x.face, x.h) < std::tie(y.lo, y.hi, y.face, y.h);
  });
  std::vector<FaceEdge> out;
  for (size_t i = 0; i < entries.size();) {
    size_t j = i;
    while (j < entries.size() && entries[j].lo == entries[i].lo && entries[j].hi == entries[i].hi) ++j;
    for (size_t x = i; x < j; ++x)
      for (size_t y = x + 1; y < j; ++y) {
        if (entries[x].face == entries[y].face) continue;
        const auto hx = io::TriMesh::HalfedgeHandle(entries[x].h), hy = io::TriMesh::HalfedgeHandle(entries[y].h);
        out.push_back({entries[x].face, entries[y].face, tri.to_vertex_handle(hx).idx(), tri.from_vertex_handle(hx).idx(),
                       tri.to_vertex_handle(tri.next_halfedge_handle(hx)).idx(),
                       tri.to_vertex_handle(tri.next_halfedge_handle(hy)).idx()});
      }
    i = j;
  }
  return out;
}

std::vector<int> faceNeighbours(const io::Mesh& mesh, bool weld) {
  const auto& tri = mesh.tri;
  std::vector<int> nb(mesh.faceCount() * 3, -1);
  // Slot of an edge in its face: the halfedge's position in the face's loop.
  auto slot = [&](int face, int a, int b) {
    int k = 0;
    for (auto h : tri.fh_range(io::TriMesh::FaceHandle(face))) {
      if (k >= 3) break;
      const int to = tri.to_vertex_handle(h).idx(), from = tri.from_vertex_handle(h).idx();
      if ((to == a && from == b) || (to == b && from == a)) return k;
      ++k;
    }
    return -1;
  };
  for (const FaceEdge& e : weldedFaceEdges(mesh, weld)) {
    const int k1 = slot(e.f1, e.a, e.b);
    if (k1 >= 0 && nb[size_t(e.f1) * 3 + size_t(k1)] < 0) nb[size_t(e.f1) * 3 + size_t(k1)] = e.f2;
    // f2's edge: its vertices at the welded positions of a and b.
    int k2 = -1, k = 0;
    const auto& pa = tri.point(io::TriMesh::VertexHandle(e.a));
    const auto& pb = tri.point(io::TriMesh::VertexHandle(e.b));
    for (auto h : tri.fh_range(io::TriMesh::FaceHandle(e.f2))) {
      if (k >= 3) break;
      const auto& pt = tri.point(tri.to_vertex_handle(h));
      const auto& pf = tri.point(tri.from_vertex_handle(h));
      if ((pt == pa && pf == pb) || (pt == pb && pf == pa)) k2 = k;
      ++k;
    }
    if (k2 >= 0 && nb[size_t(e.f2) * 3 + size_t(k2)] < 0) nb[size_t(e.f2) * 3 + size_t(k2)] = e.f1;
  }
  return nb;
}

std::vector<float> bilateralFaces(const std::vector<int>& nb, const std::vector<float>& values) {
  const size_t n = values.size();
  const int window = int(std::sqrt(double(n) / 2000.0)) + 1;
  const double spatial = window / 2.0;
  std::vector<float> out(n);
  std::vector<int> ring(n, -1), members;
  for (size_t f = 0; f < n; ++f) {
    // Breadth first over the dual graph up to `window` rings (CGAL's Neighbor_selector_by_edge).
    members.clear();
    members.push_back(int(f));
    ring[f] = 0;
    for (size_t head = 0; head < members.size(); ++head) {
      const int g = members[head];
      if (ring[size_t(g)] >= window) continue;
      for (int k = 0; k < 3; ++k) {
        const int h = nb[size_t(g) * 3 + size_t(k)];
        if (h < 0 || ring[size_t(h)] >= 0) continue;
        ring[size_t(h)] = ring[size_t(g)] + 1;
        members.push_back(h);
      }
    }
    const double v0 = values[f];
    double dev = 0;
    for (int g : members) dev += (values[size_t(g)] - v0) * (values[size_t(g)] - v0);
    dev = std::sqrt(dev / double(members.size()));
    if (dev == 0) {
      out[f] = float(v0);
    } else {
      const double range = 1.5 * dev;
      double s = 0, sw = 0;
      for (int g : members) {
        const double dr = double(ring[size_t(g)]) / spatial, dv = (values[size_t(g)] - v0) / range;
        const double w = std::exp(-0.5 * dr * dr) * std::exp(-0.5 * dv * dv);
        s += w * values[size_t(g)];
        sw += w;
      }
      out[f] = float(s / sw);
    }
    for (int g : members) ring[size_t(g)] = -1;
  }
  return out;
}

}  // namespace detail

namespace {

using Caster = std::function<std::vector<RayHit>(const Bvh&, const std::vector<Ray>&, const std::vector<int>&)>;

ShapeDiameter computeSdf(const io::Mesh& mesh, const SdfOptions& o, const Caster& cast) {
  const auto t0 = std::chrono::steady_clock::now();
  o.check();
  RETEX_CHECK_INPUT(mesh.faceCount() > 0, "mesh", "mesh has no faces (no shape diameter)");
  const Bvh bvh = buildBvh(mesh, o.bvh);
  const size_t nf = mesh.faceCount();
  const auto& tri = mesh.tri;
  // Centroids and unit normals (double, then float for the rays).
  std::vector<double> cen(nf * 3), nrm(nf * 3);
  std::vector<char> valid(nf, 0);
  for (auto f : tri.faces()) {
    double p[3][3] = {};
    int k = 0;
    for (auto v : tri.fv_range(f)) {
      const auto& q = tri.point(v);
      for (int j = 0; j < 3; ++j) p[k][j] = q[j];
      if (++k == 3) break;
    }
    const size_t i = size_t(f.idx());
    const double e1[3] = {p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]};
    const double e2[3] = {p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]};
    const double c[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    const double len = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    for (int j = 0; j < 3; ++j) {
      cen[i * 3 + size_t(j)] = (p[0][j] + p[1][j] + p[2][j]) / 3.0;
      nrm[i * 3 + size_t(j)] = len > 0 ? c[j] / len : 0;
    }
    valid[i] = len > 0 && std::isfinite(len);
  }
  std::vector<double> local, theta, weight;
  detail::sdfCone(o, local, theta, weight);
  const size_t nr = size_t(o.rays);
  const float tmin = 1e-5f * bvh.diagonal, tmax = bvh.diagonal;
  std::vector<float> sdf(nf, -1.0f);
  ShapeDiameter out;
  double cast_ms = 0;
  const size_t faces_per_launch = std::max<size_t>(1, o.max_rays_per_launch / nr);
  std::vector<Ray> rays;
  std::vector<int> ignore;
  std::vector<size_t> ray_face;
  std::vector<double> dist, th;
  for (size_t f0 = 0; f0 < nf; f0 += faces_per_launch) {
    const size_t f1 = std::min(nf, f0 + faces_per_launch);
    rays.clear();
    ignore.clear();
    ray_face.clear();
    for (size_t f = f0; f < f1; ++f) {
      if (!valid[f]) continue;
      const double a[3] = {-nrm[f * 3], -nrm[f * 3 + 1], -nrm[f * 3 + 2]};
      // A basis (b1, b2) of the plane orthogonal to the axis a.
      double t[3] = {1, 0, 0};
      if (std::abs(a[0]) > 0.9) t[0] = 0, t[1] = 1;
      double b1[3] = {a[1] * t[2] - a[2] * t[1], a[2] * t[0] - a[0] * t[2], a[0] * t[1] - a[1] * t[0]};
      const double l1 = std::sqrt(b1[0] * b1[0] + b1[1] * b1[1] + b1[2] * b1[2]);
      for (double& v : b1) v /= l1;
      const double b2[3] = {a[1] * b1[2] - a[2] * b1[1], a[2] * b1[0] - a[0] * b1[2], a[0] * b1[1] - a[1] * b1[0]};
      for (size_t r = 0; r < nr; ++r) {
        const double* l = &local[r * 3];
        Ray ray{};
        for (int j = 0; j < 3; ++j) {
          ray.origin[j] = float(cen[f * 3 + size_t(j)]);
          ray.dir[j] = float(l[0] * b1[j] + l[1] * b2[j] + l[2] * a[j]);
        }
        ray.tmin = tmin;
        ray.tmax = tmax;
        rays.push_back(ray);
        ignore.push_back(int(f));
        ray_face.push_back(f);
      }
    }
    if (rays.empty()) continue;
    const auto c0 = std::chrono::steady_clock::now();
    const std::vector<RayHit> hits = cast(bvh, rays, ignore);
    cast_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - c0).count();
    out.rays_cast += rays.size();
    // The rays of one face are consecutive.
    for (size_t i = 0; i < rays.size(); i += nr) {
      const size_t f = ray_face[i];
      dist.clear();
      th.clear();
      for (size_t r = 0; r < nr; ++r) {
        const RayHit& h = hits[i + r];
        if (h.face < 0) continue;
        const double* nh = &nrm[size_t(h.face) * 3];
        const float* d = rays[i + r].dir;
        if (!(d[0] * nh[0] + d[1] * nh[1] + d[2] * nh[2] > 0)) continue;
        dist.push_back(h.t);
        th.push_back(weight[r]);
      }
      sdf[f] = float(detail::robustSdf(dist, th, o.outlier_deviations, o.outliers == SdfOutliers::mad));
    }
  }
  out.cast_ms = cast_ms;
  // Missing faces: the mean of their known neighbours, ring after ring; the rest the minimum.
  const std::vector<int> nb = detail::faceNeighbours(mesh, o.weld_vertices);
  float lo = std::numeric_limits<float>::infinity();
  for (size_t f = 0; f < nf; ++f) {
    if (sdf[f] < 0) ++out.missing;
    else lo = std::min(lo, sdf[f]);
  }
  if (!std::isfinite(lo)) lo = 0;
  for (bool changed = out.missing > 0; changed;) {
    changed = false;
    std::vector<float> next = sdf;
    for (size_t f = 0; f < nf; ++f) {
      if (sdf[f] >= 0) continue;
      double s = 0;
      int k = 0;
      for (int j = 0; j < 3; ++j) {
        const int g = nb[f * 3 + size_t(j)];
        if (g >= 0 && sdf[size_t(g)] >= 0) s += sdf[size_t(g)], ++k;
      }
      if (k > 0) next[f] = float(s / k), changed = true;
    }
    sdf.swap(next);
  }
  for (float& v : sdf)
    if (v < 0) v = lo;
  out.raw = sdf;
  std::vector<float> smoothed = o.smooth ? detail::bilateralFaces(nb, sdf) : sdf;
  const auto [mn, mx] = std::minmax_element(smoothed.begin(), smoothed.end());
  out.value_min = *mn;
  out.value_max = *mx;
  const double span = out.value_max - out.value_min;
  out.values.resize(nf);
  for (size_t f = 0; f < nf; ++f) out.values[f] = span > 0 ? float((smoothed[f] - out.value_min) / span) : 0.0f;
  out.total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace

ShapeDiameter shapeDiameter(cl::Context& ctx, const io::Mesh& mesh, const SdfOptions& options) {
  std::unique_ptr<RayCaster> caster;
  const Bvh* built = nullptr;
  double kernel_ms = 0;
  ShapeDiameter out = computeSdf(mesh, options, [&](const Bvh& bvh, const std::vector<Ray>& rays, const std::vector<int>& ignore) {
    if (built != &bvh) caster = std::make_unique<RayCaster>(ctx, bvh), built = &bvh;
    std::vector<RayHit> hits = caster->cast(rays, ignore);
    kernel_ms += cl::eventMs(caster->lastEvent());
    return hits;
  });
  out.kernel_ms = kernel_ms;
  return out;
}

namespace ref {
ShapeDiameter shapeDiameter(const io::Mesh& mesh, const SdfOptions& options) {
  return computeSdf(mesh, options, [](const Bvh& bvh, const std::vector<Ray>& rays, const std::vector<int>& ignore) {
    return castRays(bvh, rays, ignore);
  });
}
}  // namespace ref

}  // namespace retex::geom
