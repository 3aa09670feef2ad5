// C++ twin of kernels/synth/quilt.cl: the overlap SSD in the same order of float
// operations (this file is compiled with -ffp-contract=off), and the same driver.
#include <vector>

#include "core/error.h"
#include "synth/quilt.h"

namespace retex::ref {

cv::Mat quiltErrorMap(const cv::Mat& exemplar, const cv::Mat& target, int overlap_left, int overlap_top) {
  const cv::Mat ex = detail::quiltExemplar(exemplar);
  detail::checkQuiltTarget(ex, target, overlap_left, overlap_top);
  const int block = target.rows, nx = ex.cols - block + 1, ny = ex.rows - block + 1;
  // Planes, as the kernel sees them.
  std::vector<cv::Mat> ep, tp;
  cv::split(ex, ep);
  cv::split(target, tp);
  cv::Mat err(ny, nx, CV_32FC1);
  for (int cy = 0; cy < ny; ++cy)
    for (int cx = 0; cx < nx; ++cx) {
      // Per channel and column parity, as the kernel's lanes r0 r1 g0 g1 b0 b1.
      float sums[3][2] = {};
      for (int y = 0; y < block; ++y) {
        const int w = y < overlap_top ? block : overlap_left;
        for (int j = 0; j < w; ++j)
          for (int c = 0; c < 3; ++c) {
            const float d = ep[std::size_t(c)].ptr<float>(cy + y)[cx + j] - tp[std::size_t(c)].ptr<float>(y)[j];
            sums[c][j & 1] += d * d;
          }
      }
      err.at<float>(cy, cx) = ((sums[0][0] + sums[0][1]) + (sums[1][0] + sums[1][1])) + (sums[2][0] + sums[2][1]);
    }
  return err;
}

QuiltResult quilt(const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options) {
  const cv::Mat ex = detail::quiltExemplar(exemplar);
  return detail::quiltWith(ex, size, options, [&](const cv::Mat& t, int ol, int ot) {
    return quiltErrorMap(ex, t, ol, ot);
  });
}

}  // namespace retex::ref
