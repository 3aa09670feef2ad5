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
      float l8c[3][2][8] = {};  // per channel and row parity, as the kernel's r0 r1 g0 g1 b0 b1
      float l4[4] = {0, 0, 0, 0}, l2[2] = {0, 0};
      float tail = 0.0f;
      // Adds the squared differences of `n` pixels at column j into lanes[0..n).
      auto chunk = [&](float* lanes, int n, int row, int j) {
        for (int c = 0; c < 3; ++c) {
          const float* e = ep[std::size_t(c)].ptr<float>(cy + row) + cx + j;
          const float* t = tp[std::size_t(c)].ptr<float>(row) + j;
          for (int l = 0; l < n; ++l) {
            const float d = e[l] - t[l];
            lanes[l] += d * d;
          }
        }
      };
      for (int y = 0; y < block; ++y) {
        const int w = y < overlap_top ? block : overlap_left;
        int j = 0;
        for (; j + 8 <= w; j += 8)
          for (int c = 0; c < 3; ++c) {
            const float* e = ep[std::size_t(c)].ptr<float>(cy + y) + cx + j;
            const float* t = tp[std::size_t(c)].ptr<float>(y) + j;
            float* lanes = l8c[c][y & 1];
            for (int l = 0; l < 8; ++l) {
              const float d = e[l] - t[l];
              lanes[l] += d * d;
            }
          }
        if (j + 4 <= w) {
          chunk(l4, 4, y, j);
          j += 4;
        }
        if (j + 2 <= w) {
          chunk(l2, 2, y, j);
          j += 2;
        }
        if (j < w) chunk(&tail, 1, y, j);
      }
      // The kernel's hsum8(v) = hsum4(v.lo + v.hi), hsum4(v) = (v0 + v2) + (v1 + v3).
      float l8[8];
      for (int l = 0; l < 8; ++l)
        l8[l] = ((l8c[0][0][l] + l8c[0][1][l]) + (l8c[1][0][l] + l8c[1][1][l])) + (l8c[2][0][l] + l8c[2][1][l]);
      const float h[4] = {l8[0] + l8[4], l8[1] + l8[5], l8[2] + l8[6], l8[3] + l8[7]};
      const float s8 = (h[0] + h[2]) + (h[1] + h[3]), s4 = (l4[0] + l4[2]) + (l4[1] + l4[3]);
      err.at<float>(cy, cx) = ((s8 + s4) + (l2[0] + l2[1])) + tail;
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
