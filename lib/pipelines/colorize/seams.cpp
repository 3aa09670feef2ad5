#include "pipelines/colorize/seams.h"

#include <cmath>

#include "core/error.h"
#include "solve/multigrid.h"

namespace retex::colorize {

void SeamOptions::check() const {
  RETEX_CHECK_ARG(max_cycles >= 1 && max_cycles <= 1000, "max_cycles", "max_cycles must be in [1, 1000], got {}", max_cycles);
}

namespace {

double meanJump(const cv::Mat& tex, const cv::Mat& view) {
  double s = 0;
  size_t n = 0;
  for (int y = 0; y < tex.rows; ++y)
    for (int x = 0; x < tex.cols; ++x) {
      const int v = view.at<int>(y, x);
      if (v < 0) continue;
      for (int k = 0; k < 2; ++k) {
        const int xx = x + (k == 0), yy = y + (k == 1);
        if (xx >= tex.cols || yy >= tex.rows) continue;
        const int w = view.at<int>(yy, xx);
        if (w < 0 || w == v) continue;
        const cv::Vec3f d = tex.at<cv::Vec3f>(y, x) - tex.at<cv::Vec3f>(yy, xx);
        s += (std::abs(d[0]) + std::abs(d[1]) + std::abs(d[2])) / 3.0;
        ++n;
      }
    }
  return n ? s / double(n) : 0.0;
}

}  // namespace

SeamReport levelSeams(cl::Context& ctx, cv::Mat& texture, const cv::Mat& texel_view, const SeamOptions& o) {
  o.check();
  RETEX_CHECK_INPUT(texture.type() == CV_32FC3 && texel_view.type() == CV_32SC1 && texture.size() == texel_view.size(),
                    "texture", "texture and view map must be RGB float / int32 of one size");
  SeamReport rep;
  rep.mean_jump_before = meanJump(texture, texel_view);
  cv::Mat domain = texel_view >= 0, fixed(texture.size(), CV_8UC1, cv::Scalar(0));
  cv::Mat target(texture.size(), CV_32FC3, cv::Scalar(0, 0, 0));
  const int dx[4] = {1, -1, 0, 0}, dy[4] = {0, 0, 1, -1};
  for (int y = 0; y < texture.rows; ++y)
    for (int x = 0; x < texture.cols; ++x) {
      const int v = texel_view.at<int>(y, x);
      if (v < 0) continue;
      cv::Vec3f s(0, 0, 0);
      int n = 0;
      for (int k = 0; k < 4; ++k) {
        const int xx = x + dx[k], yy = y + dy[k];
        if (xx < 0 || yy < 0 || xx >= texture.cols || yy >= texture.rows) continue;
        const int w = texel_view.at<int>(yy, xx);
        if (w < 0 || w == v) continue;
        s += texture.at<cv::Vec3f>(yy, xx);
        ++n;
      }
      if (n) {
        fixed.at<uchar>(y, x) = 255;
        target.at<cv::Vec3f>(y, x) = 0.5f * (s / float(n) - texture.at<cv::Vec3f>(y, x));
        ++rep.seam_texels;
      }
    }
  if (!o.enabled || rep.seam_texels == 0 || cv::countNonZero(domain) == 0) {
    rep.mean_jump_after = rep.mean_jump_before;
    return rep;
  }
  std::vector<cv::Mat> tc, corr(3);
  cv::split(target, tc);
  solve::MultigridOptions mo;
  mo.max_cycles = o.max_cycles;
  for (int c = 0; c < 3; ++c) {
    solve::PoissonProblem prob;
    prob.domain = domain;
    prob.fixed = fixed;
    prob.value = tc[size_t(c)];
    solve::solvePoisson(ctx, prob, corr[size_t(c)], mo);
  }
  for (int y = 0; y < texture.rows; ++y)
    for (int x = 0; x < texture.cols; ++x) {
      if (!domain.at<uchar>(y, x)) continue;
      cv::Vec3f& t = texture.at<cv::Vec3f>(y, x);
      for (int c = 0; c < 3; ++c) {
        const float g = corr[size_t(c)].at<float>(y, x);
        if (std::isfinite(g)) t[c] = std::clamp(t[c] + g, 0.f, 1.f);
      }
    }
  rep.mean_jump_after = meanJump(texture, texel_view);
  return rep;
}

}  // namespace retex::colorize
