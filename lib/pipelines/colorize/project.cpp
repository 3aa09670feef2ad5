#include "pipelines/colorize/project.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "geom/views.h"

namespace retex::colorize {

void ProjectionOptions::check() const {
  RETEX_CHECK_ARG(atlas_size >= 64 && atlas_size <= 8192, "atlas_size", "atlas_size must be in [64, 8192], got {}", atlas_size);
  RETEX_CHECK_ARG(depth_tolerance > 0 && std::isfinite(depth_tolerance), "depth_tolerance",
                  "depth_tolerance must be > 0, got {}", depth_tolerance);
  RETEX_CHECK_ARG(fill_iterations >= 0 && fill_iterations <= 4096, "fill_iterations",
                  "fill_iterations must be in [0, 4096], got {}", fill_iterations);
}

std::vector<std::vector<int>> rankViews(const io::Mesh& mesh, const std::vector<ProjectionView>& views) {
  const size_t F = mesh.tri.n_faces();
  std::vector<std::vector<double>> score(views.size(), std::vector<double>(F, 0.0));
  for (size_t v = 0; v < views.size(); ++v) {
    const geom::RasterMaps& m = *views[v].maps;
    const geom::Camera& cam = views[v].camera;
    for (int y = 0; y < m.face.rows; ++y)
      for (int x = 0; x < m.face.cols; ++x) {
        const int f = m.face.at<int>(y, x);
        if (f < 0 || size_t(f) >= F) continue;
        cv::Vec3d ray = cam.unproject(x + 0.5, y + 0.5, 1.0) - cam.center();
        if (cam.orthographic) ray = cam.forward();
        ray /= std::max(1e-12, cv::norm(ray));
        const cv::Vec3f n = m.face_normal.empty() ? m.normal.at<cv::Vec3f>(y, x) : m.face_normal.at<cv::Vec3f>(y, x);
        score[v][size_t(f)] += std::abs(ray.dot(cv::Vec3d(n[0], n[1], n[2])));
      }
  }
  std::vector<std::vector<int>> out(F);
  for (size_t f = 0; f < F; ++f) {
    for (size_t v = 0; v < views.size(); ++v)
      if (score[v][f] > 0) out[f].push_back(int(v));
    std::stable_sort(out[f].begin(), out[f].end(), [&](int a, int b) { return score[size_t(a)][f] > score[size_t(b)][f]; });
  }
  return out;
}

void dilateFill(cv::Mat& image, cv::Mat& known, int rounds) {
  for (int r = 0; r < rounds; ++r) {
    cv::Mat next = image.clone(), nk = known.clone();
    int filled = 0, left = 0;
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x) {
        if (known.at<uchar>(y, x)) continue;
        cv::Vec3f s(0, 0, 0);
        int n = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= image.cols || yy >= image.rows || !known.at<uchar>(yy, xx)) continue;
            s += image.at<cv::Vec3f>(yy, xx);
            ++n;
          }
        if (n) {
          next.at<cv::Vec3f>(y, x) = s / float(n);
          nk.at<uchar>(y, x) = 255;
          ++filled;
        } else {
          ++left;
        }
      }
    image = next;
    known = nk;
    if (filled == 0 || left == 0) break;
  }
}

Projection projectViews(const io::Mesh& mesh, const std::vector<ProjectionView>& views, const cv::Vec3d& up,
                        const ProjectionOptions& o) {
  o.check();
  RETEX_CHECK_INPUT(mesh.tri.n_faces() > 0, "mesh", "mesh has no faces");
  RETEX_CHECK_INPUT(!views.empty(), "views", "no views to project");
  const std::vector<std::vector<int>> rank = rankViews(mesh, views);
  Projection out;
  out.uv_mesh = mesh;
  geom::UvChartOptions uo;
  uo.up = up;
  uo.auto_atlas_size = o.atlas_size;
  out.atlas = geom::computeUvCharts(out.uv_mesh, uo);
  const geom::MeshCorners corners = geom::flattenCorners(out.uv_mesh);
  const int W = out.atlas.width, H = out.atlas.height;
  out.texture = cv::Mat(H, W, CV_32FC3, cv::Scalar(0, 0, 0));
  out.texel_view = cv::Mat(H, W, CV_32SC1, cv::Scalar(-1));
  out.texel_face = cv::Mat(H, W, CV_32SC1, cv::Scalar(-1));
  const size_t F = corners.faces();
  out.face_view.assign(F, -1);
  out.view_face_share.assign(views.size(), 0.0);
  const double tol = o.depth_tolerance * geom::boundingSphere(mesh).radius;
  size_t unseen = 0;
  for (size_t f = 0; f < F; ++f) {
    if (!rank[f].empty()) {
      out.face_view[f] = rank[f][0];
      out.view_face_share[size_t(rank[f][0])] += 1.0 / double(F);
    } else {
      ++unseen;
    }
    cv::Point2d t[3];
    cv::Vec3d p[3];
    for (int k = 0; k < 3; ++k) {
      t[k] = cv::Point2d(corners.uvs[6 * f + 2 * size_t(k)] * W, (1.0 - corners.uvs[6 * f + 2 * size_t(k) + 1]) * H);
      p[k] = cv::Vec3d(corners.positions[9 * f + 3 * size_t(k)], corners.positions[9 * f + 3 * size_t(k) + 1],
                       corners.positions[9 * f + 3 * size_t(k) + 2]);
    }
    const double area = (t[1].x - t[0].x) * (t[2].y - t[0].y) - (t[2].x - t[0].x) * (t[1].y - t[0].y);
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, int(std::floor(std::min({t[0].x, t[1].x, t[2].x})))),
              x1 = std::min(W - 1, int(std::ceil(std::max({t[0].x, t[1].x, t[2].x})))),
              y0 = std::max(0, int(std::floor(std::min({t[0].y, t[1].y, t[2].y})))),
              y1 = std::min(H - 1, int(std::ceil(std::max({t[0].y, t[1].y, t[2].y}))));
    const double eps = 1e-6;
    // The views to try: the `first` ones, then the ranking.
    std::vector<int> order;
    for (size_t v = 0; v < views.size(); ++v)
      if (views[v].first && !views[v].trusted.empty()) order.push_back(int(v));
    for (int v : rank[f])
      if (!views[size_t(v)].first || views[size_t(v)].trusted.empty()) order.push_back(v);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double b1 = ((px - t[0].x) * (t[2].y - t[0].y) - (t[2].x - t[0].x) * (py - t[0].y)) / area;
        const double b2 = ((t[1].x - t[0].x) * (py - t[0].y) - (px - t[0].x) * (t[1].y - t[0].y)) / area;
        const double b0 = 1 - b1 - b2;
        if (b0 < -eps || b1 < -eps || b2 < -eps) continue;
        out.texel_face.at<int>(y, x) = int(f);
        const cv::Vec3d P = p[0] * b0 + p[1] * b1 + p[2] * b2;
        int fallback = -1;
        cv::Vec3d fq;
        auto sampleAt = [&](int v, const cv::Vec3d& q) {
          const ProjectionView& pv = views[size_t(v)];
          const double sx = std::clamp(q[0] - 0.5, 0.0, double(pv.image.cols - 1)),
                       sy = std::clamp(q[1] - 0.5, 0.0, double(pv.image.rows - 1));
          const int ix = int(sx), iy = int(sy), jx = std::min(ix + 1, pv.image.cols - 1), jy = std::min(iy + 1, pv.image.rows - 1);
          const float fx = float(sx - ix), fy = float(sy - iy);
          out.texture.at<cv::Vec3f>(y, x) =
              (pv.image.at<cv::Vec3f>(iy, ix) * (1 - fx) + pv.image.at<cv::Vec3f>(iy, jx) * fx) * (1 - fy) +
              (pv.image.at<cv::Vec3f>(jy, ix) * (1 - fx) + pv.image.at<cv::Vec3f>(jy, jx) * fx) * fy;
          out.texel_view.at<int>(y, x) = v;
        };
        for (int v : order) {
          const ProjectionView& pv = views[size_t(v)];
          const cv::Vec3d q = pv.camera.project(P);
          if (!(q[2] > 0) || q[0] < 0 || q[1] < 0 || q[0] >= pv.camera.width || q[1] >= pv.camera.height) continue;
          const int qx = std::min(int(q[0]), pv.camera.width - 1), qy = std::min(int(q[1]), pv.camera.height - 1);
          if (pv.maps->face.at<int>(qy, qx) != int(f) && std::abs(pv.maps->depth.at<float>(qy, qx) - q[2]) > tol) continue;
          if (!pv.trusted.empty() && !pv.trusted.at<uchar>(qy, qx)) {
            if (fallback < 0 && !pv.first) fallback = v, fq = q;
            continue;
          }
          sampleAt(v, q);
          fallback = -2;
          break;
        }
        if (fallback >= 0) sampleAt(fallback, fq);
      }
  }
  out.unseen_faces = double(unseen) / double(std::max<size_t>(1, F));
  return out;
}

}  // namespace retex::colorize
