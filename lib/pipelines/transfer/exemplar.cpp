#include "pipelines/transfer/exemplar.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "geom/uv_charts.h"

namespace retex::transfer {

void ExemplarOptions::check() const {
  RETEX_CHECK_ARG(min_side >= 1, "min_side", "must be >= 1, got {}", min_side);
  RETEX_CHECK_ARG(exemplar_side >= 16 && exemplar_side <= 1024, "exemplar_side", "must be 16..1024, got {}",
                  exemplar_side);
  RETEX_CHECK_ARG(normal_degrees > 0 && normal_degrees < 90, "normal_degrees", "must be in (0, 90), got {}",
                  normal_degrees);
  RETEX_CHECK_ARG(max_distortion > 0 && std::isfinite(max_distortion), "max_distortion", "must be > 0, got {}",
                  max_distortion);
  RETEX_CHECK_ARG(depth_tolerance > 0 && std::isfinite(depth_tolerance), "depth_tolerance", "must be > 0, got {}",
                  depth_tolerance);
  RETEX_CHECK_ARG(max_view_degrees > 0 && max_view_degrees < 90, "max_view_degrees", "must be in (0, 90), got {}",
                  max_view_degrees);
  RETEX_CHECK_ARG(part_margin_px >= 0 && part_margin_px <= 256, "part_margin_px", "must be 0..256, got {}",
                  part_margin_px);
  RETEX_CHECK_ARG(min_resolution >= 0 && std::isfinite(min_resolution), "min_resolution", "must be >= 0, got {}",
                  min_resolution);
  RETEX_CHECK_ARG(min_gain >= 0, "min_gain", "must be >= 0, got {}", min_gain);
}

namespace {

using Vec3 = cv::Vec3d;
using P2 = cv::Point2d;

Vec3 toVec(const OpenMesh::Vec3f& p) { return {double(p[0]), double(p[1]), double(p[2])}; }
double cross2(const P2& a, const P2& b) { return a.x * b.y - a.y * b.x; }

// Barycentric coordinates of q in the 2D triangle (a, b, c); false for a degenerate triangle.
bool bary2(const P2& q, const P2& a, const P2& b, const P2& c, double& wa, double& wb, double& wc) {
  const double area = cross2(b - a, c - a);
  if (!(std::abs(area) > 1e-300)) return false;
  wb = cross2(q - a, c - a) / area;
  wc = cross2(b - a, q - a) / area;
  wa = 1 - wb - wc;
  return true;
}

struct Tri {
  Vec3 p[3];   // 3D corners
  P2 t[3];     // chart texel coordinates (v up)
  Vec3 n;      // unit face normal
};

// Per texel of a source map (photo coordinates per texel, -1 outside): the smaller singular
// value of its Jacobian (photo pixels per texel along the worst direction), by central
// differences where the neighbours are mapped, one-sided at an edge; NaN where unknown.
cv::Mat photoResolution(const cv::Mat& source, const cv::Mat& keep) {
  cv::Mat out(source.size(), CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  auto ok = [&](int x, int y) { return x >= 0 && y >= 0 && x < source.cols && y < source.rows && keep.at<uchar>(y, x); };
  for (int y = 0; y < source.rows; ++y)
    for (int x = 0; x < source.cols; ++x) {
      if (!ok(x, y)) continue;
      cv::Vec2f dx, dy;
      if (ok(x + 1, y) && ok(x - 1, y)) dx = (source.at<cv::Vec2f>(y, x + 1) - source.at<cv::Vec2f>(y, x - 1)) * 0.5f;
      else if (ok(x + 1, y)) dx = source.at<cv::Vec2f>(y, x + 1) - source.at<cv::Vec2f>(y, x);
      else if (ok(x - 1, y)) dx = source.at<cv::Vec2f>(y, x) - source.at<cv::Vec2f>(y, x - 1);
      else continue;
      if (ok(x, y + 1) && ok(x, y - 1)) dy = (source.at<cv::Vec2f>(y + 1, x) - source.at<cv::Vec2f>(y - 1, x)) * 0.5f;
      else if (ok(x, y + 1)) dy = source.at<cv::Vec2f>(y + 1, x) - source.at<cv::Vec2f>(y, x);
      else if (ok(x, y - 1)) dy = source.at<cv::Vec2f>(y, x) - source.at<cv::Vec2f>(y - 1, x);
      else continue;
      // Singular values of [dx dy]: sqrt of the eigenvalues of its Gram matrix.
      const double a = dx.dot(dx), b = dx.dot(dy), c = dy.dot(dy);
      const double tr = a + c, det = a * c - b * b;
      const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
      out.at<float>(y, x) = float(std::sqrt(std::max(0.0, 0.5 * tr - disc)));
    }
  return out;
}

}  // namespace

cv::Rect largestKnownRect(const cv::Mat& known, cv::Point2d centre) {
  const cv::Mat holes = (known == 0) / 255;  // 0 / 1, 8-bit
  cv::Mat integral;
  cv::integral(holes, integral, CV_32S);
  auto holesIn = [&](int x, int y, int w, int h) {
    return integral.at<int>(y + h, x + w) - integral.at<int>(y, x + w) - integral.at<int>(y + h, x) +
           integral.at<int>(y, x);
  };
  const int W = known.cols, H = known.rows;
  cv::Rect best;
  for (int s = std::min(W, H); s >= 1 && best.area() == 0; --s) {
    double best_d = HUGE_VAL;
    for (int y = 0; y + s <= H; ++y)
      for (int x = 0; x + s <= W; ++x) {
        if (holesIn(x, y, s, s)) continue;
        const double d = std::hypot(x + 0.5 * s - centre.x, y + 0.5 * s - centre.y);
        if (d < best_d) {
          best_d = d;
          best = cv::Rect(x, y, s, s);
        }
      }
  }
  if (best.area() == 0) return best;
  // Widen: each side in turn while hole-free and the aspect stays <= 2.
  bool grew = true;
  while (grew) {
    grew = false;
    const int lo = std::min(best.width, best.height);
    if (best.width + 1 <= 2 * lo) {
      if (best.x > 0 && !holesIn(best.x - 1, best.y, 1, best.height)) {
        --best.x;
        ++best.width;
        grew = true;
      } else if (best.x + best.width < W && !holesIn(best.x + best.width, best.y, 1, best.height)) {
        ++best.width;
        grew = true;
      }
    }
    const int lo2 = std::min(best.width, best.height);
    if (best.height + 1 <= 2 * lo2) {
      if (best.y > 0 && !holesIn(best.x, best.y - 1, best.width, 1)) {
        --best.y;
        ++best.height;
        grew = true;
      } else if (best.y + best.height < H && !holesIn(best.x, best.y + best.height, best.width, 1)) {
        ++best.height;
        grew = true;
      }
    }
  }
  return best;
}

ExtendedExemplar extendExemplar(const Patch& ref, const SurfaceView& s, const ExemplarOptions& o) {
  o.check();
  ExtendedExemplar out;
  if (!s.valid()) {
    out.reason = "no surface view";
    return out;
  }
  RETEX_CHECK_INPUT(!ref.image.empty(), "patch", "the reference patch is not rectified");
  const int ref_short = std::min(ref.image.cols, ref.image.rows);
  if (ref_short >= o.min_side) {
    out.reason = "reference large enough";
    return out;
  }
  const io::Mesh& mesh = *s.mesh;
  const geom::RasterMaps& maps = *s.maps;
  const geom::Camera& cam = *s.camera;
  const cv::Mat& photo = *s.photo;
  const cv::Mat& mask = *s.mask;
  const double tpu = s.texels_per_unit;
  const cv::Point seed = ref.seed;
  if (seed.x < 0 || seed.y < 0 || seed.x >= maps.depth.cols || seed.y >= maps.depth.rows) {
    out.reason = "seed outside the render";
    return out;
  }
  const float seed_depth = maps.depth.at<float>(seed);
  if (maps.face.at<int>(seed) < 0 || !std::isfinite(seed_depth)) {
    out.reason = "seed not on S";
    return out;
  }
  const Vec3 X0 = cam.unproject(seed.x + 0.5, seed.y + 0.5, seed_depth);
  const Vec3 n0 = ref.normal / std::max(1e-300, cv::norm(ref.normal));
  const int E = o.exemplar_side;
  const double radius = 1.5 * 0.5 * std::sqrt(2.0) * E / tpu;
  const double cos_n = std::cos(o.normal_degrees * CV_PI / 180.0);

  // ---- 1. region ----
  io::MeshData data;
  data.part_names = {"exemplar_region"};
  std::map<int, int> vmap;
  const io::TriMesh& tri = mesh.tri;
  for (const auto fh : tri.faces()) {
    if (mesh.partOf(fh) != ref.part) continue;
    Vec3 p[3];
    int vi[3];
    int k = 0;
    for (const auto vh : tri.fv_range(fh)) {
      if (k == 3) break;
      p[k] = toVec(tri.point(vh));
      vi[k++] = vh.idx();
    }
    if (k != 3) continue;
    const Vec3 n = (p[1] - p[0]).cross(p[2] - p[0]);
    const double nn = cv::norm(n);
    if (!(nn > 0) || n.dot(n0) / nn < cos_n) continue;
    const Vec3 c = (p[0] + p[1] + p[2]) / 3.0;
    const double edge = std::max({cv::norm(p[1] - p[0]), cv::norm(p[2] - p[1]), cv::norm(p[0] - p[2])});
    if (cv::norm(c - X0) > radius + edge) continue;
    std::vector<int> corners;
    for (int j = 0; j < 3; ++j) {
      auto it = vmap.find(vi[j]);
      if (it == vmap.end()) {
        it = vmap.emplace(vi[j], int(data.positions.size())).first;
        data.positions.push_back(tri.point(tri.vertex_handle(unsigned(vi[j]))));
      }
      corners.push_back(it->second);
    }
    data.addFace(corners, 0);
  }
  out.region_faces = int(data.faceCount());
  if (data.faceCount() == 0) {
    out.reason = "no region face";
    return out;
  }

  // ---- 2. flattening ----
  io::Mesh region;
  geom::UvAtlas atlas;
  try {
    region = io::buildMesh(data, {}, "exemplar region");
    geom::UvChartOptions uo;
    uo.texels_per_unit = tpu;
    uo.angle_limit_deg = 89;
    uo.max_angle_distortion = o.max_distortion;
    uo.max_area_distortion = o.max_distortion;
    uo.margin = 2;
    atlas = geom::computeUvCharts(region, uo);
  } catch (const Error& e) {
    out.reason = std::string("flattening failed: ") + e.what();
    return out;
  }
  std::vector<Tri> tris;
  std::vector<int> tri_chart;
  for (const auto fh : region.tri.faces()) {
    Tri t;
    int k = 0;
    for (const auto h : region.tri.fh_range(fh)) {
      if (k == 3) break;
      t.p[k] = toVec(region.tri.point(region.tri.to_vertex_handle(h)));
      const auto uv = region.tri.texcoord2D(h);
      t.t[k] = {double(uv[0]) * atlas.width, double(uv[1]) * atlas.height};
      ++k;
    }
    if (k != 3) continue;
    const Vec3 n = (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]);
    t.n = n / std::max(1e-300, cv::norm(n));
    tris.push_back(t);
    tri_chart.push_back(atlas.face_chart[size_t(fh.idx())]);
  }
  // The seed's face: its plane nearest X0 among faces whose projection contains X0.
  int seed_face = -1;
  double seed_dist = HUGE_VAL;
  double sw[3] = {1, 0, 0};
  for (size_t f = 0; f < tris.size(); ++f) {
    if (tri_chart[f] < 0) continue;
    const Tri& t = tris[f];
    const Vec3 e1 = t.p[1] - t.p[0], e2 = t.p[2] - t.p[0];
    const Vec3 u = e1 / std::max(1e-300, cv::norm(e1));
    const Vec3 v = t.n.cross(u);
    const P2 a(0, 0), b(e1.dot(u), e1.dot(v)), c(e2.dot(u), e2.dot(v));
    const Vec3 d = X0 - t.p[0];
    const P2 q(d.dot(u), d.dot(v));
    double wa, wb, wc;
    if (!bary2(q, a, b, c, wa, wb, wc)) continue;
    if (wa < -1e-6 || wb < -1e-6 || wc < -1e-6) continue;
    const double dist = std::abs(d.dot(t.n));
    if (dist < seed_dist) {
      seed_dist = dist;
      seed_face = int(f);
      sw[0] = wa;
      sw[1] = wb;
      sw[2] = wc;
    }
  }
  if (seed_face < 0) {
    out.reason = "seed face not found in the region";
    return out;
  }
  const int chart = tri_chart[size_t(seed_face)];
  const geom::UvChart& ch = atlas.charts[size_t(chart)];
  out.chart_faces = ch.faces;
  out.chart_angle_distortion = ch.angle_distortion;
  out.chart_area_distortion = ch.area_distortion;

  // ---- 3. frame: R = polar factor of the chart's Jacobian at the seed in (axis_x, axis_y) ----
  const Tri& st = tris[size_t(seed_face)];
  const P2 T0 = st.t[0] * sw[0] + st.t[1] * sw[1] + st.t[2] * sw[2];
  cv::Matx22d R;
  {
    // J: 3D tangent -> texels, from the face's two edges (J n = 0).
    const Vec3 e1 = st.p[1] - st.p[0], e2 = st.p[2] - st.p[0];
    const P2 d1 = st.t[1] - st.t[0], d2 = st.t[2] - st.t[0];
    // Express a tangent vector in the (e1, e2) basis by least squares (Gram matrix).
    const double g11 = e1.dot(e1), g12 = e1.dot(e2), g22 = e2.dot(e2), det = g11 * g22 - g12 * g12;
    if (!(std::abs(det) > 0)) {
      out.reason = "degenerate seed face";
      return out;
    }
    auto J = [&](const Vec3& w) {
      const double r1 = w.dot(e1), r2 = w.dot(e2);
      const double a = (g22 * r1 - g12 * r2) / det, b = (g11 * r2 - g12 * r1) / det;
      return d1 * a + d2 * b;
    };
    const P2 jx = J(ref.axis_x), jy = J(ref.axis_y);
    const cv::Matx22d M(jx.x, jy.x, jx.y, jy.y);
    cv::Mat w, u, vt;
    cv::SVD::compute(cv::Mat(M), w, u, vt);
    const cv::Mat r = u * vt;
    R = cv::Matx22d(r.at<double>(0, 0), r.at<double>(0, 1), r.at<double>(1, 0), r.at<double>(1, 1));
  }

  // ---- 4. sampling ----
  const cv::Size cell(atlas.width + 1, atlas.height + 1);
  // Every cell's candidates: the faces whose box covers it (a cell can be shared; keep a list).
  std::vector<std::vector<int>> cands(size_t(cell.area()));
  for (size_t f = 0; f < tris.size(); ++f) {
    if (tri_chart[f] != chart) continue;
    const Tri& t = tris[f];
    const int x0 = std::max(0, int(std::floor(std::min({t.t[0].x, t.t[1].x, t.t[2].x}))));
    const int x1 = std::min(cell.width - 1, int(std::floor(std::max({t.t[0].x, t.t[1].x, t.t[2].x}))));
    const int y0 = std::max(0, int(std::floor(std::min({t.t[0].y, t.t[1].y, t.t[2].y}))));
    const int y1 = std::min(cell.height - 1, int(std::floor(std::max({t.t[0].y, t.t[1].y, t.t[2].y}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) cands[size_t(y) * size_t(cell.width) + size_t(x)].push_back(int(f));
  }
  const double cos_view = std::cos(o.max_view_degrees * CV_PI / 180.0);
  // The part's region of the photo, away from its outline by part_margin_px (S is a proxy:
  // near a part's outline the photo may show a neighbouring part or the background).
  cv::Mat inside = (maps.part == ref.part) & (maps.face >= 0) & (mask != 0);
  if (o.part_margin_px > 0)
    cv::erode(inside, inside,
              cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * o.part_margin_px + 1, 2 * o.part_margin_px + 1}),
              {-1, -1}, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat map(E, E, CV_32FC2, cv::Scalar(-1, -1));
  cv::Mat kept = cv::Mat::zeros(E, E, CV_8UC1);
  for (int y = 0; y < E; ++y)
    for (int x = 0; x < E; ++x) {
      const P2 d((x + 0.5) - 0.5 * E, (y + 0.5) - 0.5 * E);
      const P2 q(T0.x + R(0, 0) * d.x + R(0, 1) * d.y, T0.y + R(1, 0) * d.x + R(1, 1) * d.y);
      const int cx = int(std::floor(q.x)), cy = int(std::floor(q.y));
      if (cx < 0 || cy < 0 || cx >= cell.width || cy >= cell.height) continue;
      int face = -1;
      double w3[3] = {0, 0, 0};
      for (int f : cands[size_t(cy) * size_t(cell.width) + size_t(cx)]) {
        const Tri& t = tris[size_t(f)];
        double wa, wb, wc;
        if (!bary2(q, t.t[0], t.t[1], t.t[2], wa, wb, wc)) continue;
        if (wa < -1e-9 || wb < -1e-9 || wc < -1e-9) continue;
        face = f;
        w3[0] = wa;
        w3[1] = wb;
        w3[2] = wc;
        break;
      }
      if (face < 0) continue;
      const Tri& t = tris[size_t(face)];
      const Vec3 X = t.p[0] * w3[0] + t.p[1] * w3[1] + t.p[2] * w3[2];
      const Vec3 uvz = cam.project(X);
      if (!(uvz[2] > 0) || !std::isfinite(uvz[0]) || !std::isfinite(uvz[1])) continue;
      const int px = int(std::floor(uvz[0])), py = int(std::floor(uvz[1]));
      if (px < 0 || py < 0 || px >= mask.cols || py >= mask.rows || !inside.at<uchar>(py, px)) continue;
      const float dz = maps.depth.at<float>(py, px);
      if (maps.face.at<int>(py, px) < 0 || !std::isfinite(dz) ||
          std::abs(double(dz) - uvz[2]) > o.depth_tolerance * uvz[2])
        continue;
      const Vec3 view = X - cam.unproject(uvz[0], uvz[1], 0.0);
      const double vn = cv::norm(view);
      if (!(vn > 0) || std::abs(view.dot(t.n)) / vn < cos_view) continue;
      map.at<cv::Vec2f>(y, x) = {float(uvz[0] - 0.5), float(uvz[1] - 0.5)};
      kept.at<uchar>(y, x) = 255;
    }
  // Keep the photo's resolution: texels the photo sees at less than min_resolution x the
  // reference's (median) smaller singular value of texel -> pixel are dropped (a surface
  // turning away from the camera is foreshortened, its texels upsampled and blurred).
  if (o.min_resolution > 0) {
    const cv::Mat ref_res = photoResolution(ref.source, ref.mask);
    std::vector<float> r;
    for (int y = 0; y < ref_res.rows; ++y)
      for (int x = 0; x < ref_res.cols; ++x)
        if (std::isfinite(ref_res.at<float>(y, x))) r.push_back(ref_res.at<float>(y, x));
    if (!r.empty()) {
      std::nth_element(r.begin(), r.begin() + long(r.size() / 2), r.end());
      out.reference_resolution = r[r.size() / 2];
      const cv::Mat res = photoResolution(map, kept);
      for (int y = 0; y < E; ++y)
        for (int x = 0; x < E; ++x)
          if (kept.at<uchar>(y, x) && !(res.at<float>(y, x) >= o.min_resolution * out.reference_resolution))
            kept.at<uchar>(y, x) = 0;
    }
  }
  out.sampled = {E, E};
  out.kept_texels = cv::countNonZero(kept);
  if (out.kept_texels == 0) {
    out.reason = "no texel sampled";
    return out;
  }

  // ---- 5. crop ----
  const cv::Rect crop = largestKnownRect(kept, {0.5 * E, 0.5 * E});
  if (std::min(crop.width, crop.height) < ref_short + o.min_gain) {
    out.reason = "extension not larger than the reference";
    out.patch.square = crop;
    return out;
  }
  Patch p = ref;
  p.source = map(crop).clone();
  p.mask = kept(crop).clone();
  cv::remap(photo, p.image, p.source, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  p.image.setTo(cv::Scalar::all(0), p.mask == 0);
  // Plane coordinates of texel (0, 0)'s corner relative to the seed (world units): the frame
  // is the reference's, centred on its seed.
  p.origin = {(crop.x - 0.5 * E) / tpu, (crop.y - 0.5 * E) / tpu};
  out.patch = std::move(p);
  out.used = true;
  return out;
}

}  // namespace retex::transfer
