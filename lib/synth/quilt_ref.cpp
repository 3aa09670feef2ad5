// C++ twin of kernels/synth/quilt.cl: the overlap SSD in the same order of float
// operations (this file is compiled with -ffp-contract=off), and the same driver.
#include <limits>
#include <vector>

#include "core/error.h"
#include "synth/quilt.h"

namespace retex::ref {

namespace {

// The overlap SSD map, plus the guide term when `guide` is given.
cv::Mat errorMap(const cv::Mat& ex, const cv::Mat& target, int overlap_left, int overlap_top,
                 const detail::QuiltGuideTerm* guide, cv::Mat* guide_part) {
  const int block = target.rows, nx = ex.cols - block + 1, ny = ex.rows - block + 1;
  // Planes, as the kernel sees them.
  std::vector<cv::Mat> ep, tp;
  cv::split(ex, ep);
  cv::split(target, tp);
  cv::Mat err(ny, nx, CV_32FC1);
  // The guide part of every position first (as the kernel: over channels, then cell rows,
  // then cell columns, into one float), then the skip threshold.
  cv::Mat gpart(ny, nx, CV_32FC1, cv::Scalar(0));
  float gskip = std::numeric_limits<float>::infinity();
  if (guide) {
    const int eh = ex.rows, cell = guide->cell, ncell = guide->ncell;
    for (int cy = 0; cy < ny; ++cy)
      for (int cx = 0; cx < nx; ++cx) {
        float g = 0.0f;
        for (int c = 0; c < guide->channels; ++c)
          for (int i = 0; i < ncell; ++i) {
            const float* e = guide->source_cells.ptr<float>(c * eh + cy + i * cell) + cx;
            const float* t = guide->target_cells.ptr<float>(c * ncell + i);
            for (int j = 0; j < ncell; ++j) {
              const float d = e[j * cell] - t[j];
              g += d * d;
            }
          }
        gpart.at<float>(cy, cx) = g * guide->weight;
      }
    gskip = detail::guideSkipThreshold(gpart, guide->skip_margin);
    if (guide_part) gpart.copyTo(*guide_part);
  }
  for (int cy = 0; cy < ny; ++cy)
    for (int cx = 0; cx < nx; ++cx) {
      if (guide && gpart.at<float>(cy, cx) > gskip) {
        err.at<float>(cy, cx) = std::numeric_limits<float>::max();
        continue;
      }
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
      float s = ((sums[0][0] + sums[0][1]) + (sums[1][0] + sums[1][1])) + (sums[2][0] + sums[2][1]);
      if (guide) s = s + gpart.at<float>(cy, cx);
      err.at<float>(cy, cx) = s;
    }
  return err;
}

}  // namespace

cv::Mat quiltErrorMap(const cv::Mat& exemplar, const cv::Mat& target, int overlap_left, int overlap_top) {
  const cv::Mat ex = detail::quiltExemplar(exemplar);
  detail::checkQuiltTarget(ex, target, overlap_left, overlap_top);
  return errorMap(ex, target, overlap_left, overlap_top, nullptr, nullptr);
}

cv::Mat quiltErrorMap(const cv::Mat& exemplar, const cv::Mat& target, int overlap_left, int overlap_top,
                      const detail::QuiltGuideTerm& guide, cv::Mat* guide_part) {
  const cv::Mat ex = detail::quiltExemplar(exemplar);
  detail::checkQuiltTarget(ex, target, overlap_left, overlap_top);
  detail::checkQuiltGuideTerm(ex, target.rows, guide);
  return errorMap(ex, target, overlap_left, overlap_top, &guide, guide_part);
}

QuiltResult quilt(const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options_in) {
  const cv::Mat ex = detail::quiltExemplar(exemplar);
  const QuiltOptions options = resolveQuiltBlock(ex, options_in);
  return detail::quiltWith(ex, size, options, [&](const cv::Mat& t, int ol, int ot, const cv::Mat&, cv::Mat*) {
    return quiltErrorMap(ex, t, ol, ot);
  });
}

QuiltResult quilt(const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options_in, const QuiltGuides& guides) {
  const cv::Mat ex = detail::quiltExemplar(exemplar);
  const QuiltOptions options = resolveQuiltBlock(ex, options_in);
  const QuiltGeometry geo = quiltGeometry(ex.size(), options);
  const detail::PreparedGuides pg = detail::prepareGuides(guides, ex.size(), size, geo);
  detail::QuiltGuideTerm term;
  term.source_cells = pg.source_cells;
  term.channels = pg.channels;
  term.cell = pg.cell;
  term.ncell = pg.ncell;
  term.weight = pg.weight;
  term.skip_margin = pg.skip_margin;
  return detail::quiltWith(
      ex, size, options,
      [&](const cv::Mat& t, int ol, int ot, const cv::Mat& tc, cv::Mat* gp) {
        term.target_cells = tc;
        return quiltErrorMap(ex, t, ol, ot, term, gp);
      },
      &pg);
}

}  // namespace retex::ref
