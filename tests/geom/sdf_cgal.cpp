#include "sdf_cgal.h"

#include <chrono>
#include <cmath>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/mesh_segmentation.h>

namespace retex::test {

namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using SM = CGAL::Surface_mesh<K::Point_3>;
double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}
}  // namespace

CgalSdf cgalSdfSegmentation(const io::Mesh& mesh, double cone_deg, int rays, int clusters, double lambda) {
  CgalSdf out;
  SM sm;
  std::vector<SM::Vertex_index> vi;
  for (auto v : mesh.tri.vertices()) {
    const auto& p = mesh.tri.point(v);
    vi.push_back(sm.add_vertex(K::Point_3(p[0], p[1], p[2])));
  }
  std::vector<SM::Face_index> fi;
  for (auto f : mesh.tri.faces()) {
    std::vector<SM::Vertex_index> c;
    for (auto v : mesh.tri.fv_range(f)) c.push_back(vi[size_t(v.idx())]);
    const SM::Face_index g = sm.add_face(c);
    if (g == SM::null_face()) return out;
    fi.push_back(g);
  }
  auto sdf = sm.add_property_map<SM::Face_index, double>("f:sdf", 0.0).first;
  auto seg = sm.add_property_map<SM::Face_index, std::size_t>("f:seg", 0).first;
  auto t0 = std::chrono::steady_clock::now();
  CGAL::sdf_values(sm, sdf, cone_deg * CGAL_PI / 180.0, std::size_t(rays), true);
  out.sdf_ms = msSince(t0);
  t0 = std::chrono::steady_clock::now();
  out.segments = int(CGAL::segmentation_from_sdf_values(sm, sdf, seg, std::size_t(clusters), lambda));
  out.segment_ms = msSince(t0);
  for (SM::Face_index f : fi) {
    out.values.push_back(sdf[f]);
    out.segment.push_back(int(seg[f]));
  }
  out.ok = true;
  return out;
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const size_t n = std::min(a.size(), b.size());
  if (n < 2) return 0;
  double ma = 0, mb = 0;
  for (size_t i = 0; i < n; ++i) ma += a[i], mb += b[i];
  ma /= double(n), mb /= double(n);
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < n; ++i) sab += (a[i] - ma) * (b[i] - mb), saa += (a[i] - ma) * (a[i] - ma), sbb += (b[i] - mb) * (b[i] - mb);
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0;
}

}  // namespace retex::test
