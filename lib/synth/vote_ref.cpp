// C++ twin of kernels/synth/vote.cl (same loop order and float arithmetic).
#include <cmath>

#include "synth/vote.h"

namespace retex::ref {

cv::Mat vote(const cv::Mat& source_in, const NnfMat& nnf, const VoteOptions& options, const cv::Mat& base_in,
             const cv::Mat& vote_mask) {
  options.check();
  const int tw = nnf.match.cols, th = nnf.match.rows;
  RETEX_CHECK_INPUT(tw > 0 && th > 0 && nnf.distance.size() == nnf.match.size(), "nnf", "vote needs a non-empty field");
  const float scale = 1.0f / (float(options.patch_size * options.patch_size) * options.sigma2);
  cv::Mat weight(th, tw, CV_32FC1);  // em_weights
  for (int y = 0; y < th; ++y)
    for (int x = 0; x < tw; ++x)
      weight.at<float>(y, x) = nnf.match.at<cv::Vec2i>(y, x)[0] < 0 ? 0.0f
                               : options.weight_power == 0.0f
                                   ? 1.0f
                                   : std::pow(1.0f + nnf.distance.at<float>(y, x) * scale, -options.weight_power);
  return voteWeighted(source_in, nnf, weight, options.patch_size, base_in, vote_mask);
}

cv::Mat voteWeighted(const cv::Mat& source_in, const NnfMat& nnf, const cv::Mat& weight, int patch_size,
                     const cv::Mat& base_in, const cv::Mat& vote_mask) {
  RETEX_CHECK_ARG(patch_size >= 1 && patch_size <= 31 && patch_size % 2 == 1, "patch_size",
                  "vote patch_size must be odd and in [1, 31], got {}", patch_size);
  const cv::Mat source = cl::toFloatMat(source_in);
  const int ch = source.channels(), sw = source.cols, sh = source.rows;
  RETEX_CHECK_INPUT(ch >= 1 && ch <= 4, "source", "vote needs a 1-4 channel source");
  const int tw = nnf.match.cols, th = nnf.match.rows;
  RETEX_CHECK_INPUT(tw > 0 && th > 0 && nnf.distance.size() == nnf.match.size(), "nnf", "vote needs a non-empty field");
  RETEX_CHECK_INPUT(weight.type() == CV_32FC1 && weight.size() == nnf.match.size(), "weights",
                    "vote weights must be CV_32FC1 of the field's size");
  cv::Mat base = base_in.empty() ? cv::Mat::zeros(th, tw, CV_32FC(ch)) : cl::toFloatMat(base_in);
  RETEX_CHECK_INPUT(base.size() == nnf.match.size() && base.channels() == ch, "base", "vote base differs from the field");
  const bool use_mask = !vote_mask.empty();
  if (use_mask)
    RETEX_CHECK_INPUT(vote_mask.type() == CV_8UC1 && vote_mask.size() == nnf.match.size(), "vote_mask",
                      "vote mask must be CV_8UC1 of the field's size");
  const int r = patch_size / 2;
  cv::Mat out(th, tw, CV_32FC(ch));
  const float* src = source.ptr<float>();
  for (int y = 0; y < th; ++y)
    for (int x = 0; x < tw; ++x) {
      const float* b = base.ptr<float>(y) + std::size_t(x) * ch;
      float* o = out.ptr<float>(y) + std::size_t(x) * ch;
      if (use_mask && vote_mask.at<uchar>(y, x) == 0) {
        for (int c = 0; c < ch; ++c) o[c] = b[c];
        continue;
      }
      float acc[4] = {0, 0, 0, 0};
      float wsum = 0.0f;
      for (int dy = -r; dy <= r; ++dy) {
        const int qy = y - dy;
        if (qy < 0 || qy >= th) continue;
        for (int dx = -r; dx <= r; ++dx) {
          const int qx = x - dx;
          if (qx < 0 || qx >= tw) continue;
          const float w = weight.at<float>(qy, qx);
          if (w == 0.0f) continue;
          const cv::Vec2i m = nnf.match.at<cv::Vec2i>(qy, qx);
          const int sx = m[0] + dx, sy = m[1] + dy;
          if (sx < 0 || sy < 0 || sx >= sw || sy >= sh) continue;
          const float* s = src + (std::size_t(sy) * sw + sx) * ch;
          for (int c = 0; c < ch; ++c) acc[c] += w * s[c];
          wsum += w;
        }
      }
      for (int c = 0; c < ch; ++c) o[c] = wsum > 0.0f ? acc[c] / wsum : b[c];
    }
  return out;
}

}  // namespace retex::ref
