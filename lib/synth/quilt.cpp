#include "synth/quilt.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>

#include <opencv2/imgproc.hpp>

#include "cl/buffer.h"
#include "cl/device_image.h"
#include "core/error.h"
#include "core/rng.h"

namespace retex {

void QuiltOptions::check() const {
  RETEX_CHECK_ARG(block_size == 0 || (block_size >= 2 && block_size <= 4096), "block_size",
                  "block_size must be 0 (auto) or in [2, 4096], got {}", block_size);
  RETEX_CHECK_ARG(overlap >= 0, "overlap", "overlap must be 0 (auto) or >= 1, got {}", overlap);
  RETEX_CHECK_ARG(block_size == 0 || overlap < block_size, "overlap",
                  "overlap ({}) must be smaller than block_size ({})", overlap, block_size);
  RETEX_CHECK_ARG(std::isfinite(tolerance) && tolerance >= 0.0f, "tolerance", "tolerance must be finite and >= 0, got {}",
                  tolerance);
  RETEX_CHECK_ARG(std::isfinite(error_floor) && error_floor >= 0.0f, "error_floor",
                  "error_floor must be finite and >= 0, got {}", error_floor);
  RETEX_CHECK_ARG(std::isfinite(usage_slack) && usage_slack >= 0.0f, "usage_slack",
                  "usage_slack must be finite and >= 0, got {}", usage_slack);
  RETEX_CHECK_ARG(max_offset_share > 0.0f && max_offset_share <= 1.0f, "max_offset_share",
                  "max_offset_share must be in (0, 1], got {}", max_offset_share);
}

QuiltGeometry quiltGeometry(cv::Size exemplar, const QuiltOptions& o) {
  o.check();
  const int side = std::min(exemplar.width, exemplar.height);
  RETEX_CHECK_INPUT(side >= 2, "exemplar", "the exemplar {}x{} is too small to quilt (at least 2x2)", exemplar.width,
                    exemplar.height);
  QuiltGeometry g;
  g.block = o.block_size > 0 ? o.block_size : std::min(side, std::min(64, std::max(8, side / 2)));
  RETEX_CHECK_INPUT(g.block <= side, "block_size", "block_size {} is larger than the exemplar {}x{}", g.block,
                    exemplar.width, exemplar.height);
  g.overlap = o.overlap > 0 ? o.overlap : std::max(1, g.block / 6);
  RETEX_CHECK_ARG(g.overlap < g.block, "overlap", "overlap ({}) must be smaller than the block ({})", g.overlap, g.block);
  return g;
}

double QuiltResult::tilingShare(cv::Size ex) const {
  std::map<std::pair<int, int>, std::size_t> count;
  std::size_t best = 0;
  for (int y = 0; y < source.rows; ++y)
    for (int x = 0; x < source.cols; ++x) {
      const cv::Vec2i s = source.at<cv::Vec2i>(y, x);
      const int ox = ((s[0] - x) % ex.width + ex.width) % ex.width, oy = ((s[1] - y) % ex.height + ex.height) % ex.height;
      best = std::max(best, ++count[{ox, oy}]);
    }
  return source.total() ? double(best) / double(source.total()) : 0.0;
}

std::vector<int> minimumErrorCut(const cv::Mat& error) {
  RETEX_CHECK_INPUT(error.type() == CV_32FC1 && !error.empty(), "error", "the cut needs a non-empty CV_32FC1 error");
  const int rows = error.rows, cols = error.cols;
  cv::Mat cost(rows, cols, CV_64FC1);
  for (int x = 0; x < cols; ++x) cost.at<double>(0, x) = error.at<float>(0, x);
  for (int y = 1; y < rows; ++y)
    for (int x = 0; x < cols; ++x) {
      double m = cost.at<double>(y - 1, x);
      if (x > 0) m = std::min(m, cost.at<double>(y - 1, x - 1));
      if (x + 1 < cols) m = std::min(m, cost.at<double>(y - 1, x + 1));
      cost.at<double>(y, x) = error.at<float>(y, x) + m;
    }
  std::vector<int> path(rows);
  int bx = 0;
  for (int x = 1; x < cols; ++x)
    if (cost.at<double>(rows - 1, x) < cost.at<double>(rows - 1, bx)) bx = x;
  path[rows - 1] = bx;
  for (int y = rows - 1; y > 0; --y) {
    const int x = path[y];
    int px = -1;
    for (int c = std::max(0, x - 1); c <= std::min(cols - 1, x + 1); ++c)
      if (px < 0 || cost.at<double>(y - 1, c) < cost.at<double>(y - 1, px)) px = c;
    path[y - 1] = px;
  }
  return path;
}

double cutCost(const cv::Mat& error, const std::vector<int>& path) {
  double s = 0;
  for (int y = 0; y < error.rows; ++y) s += error.at<float>(y, path[std::size_t(y)]);
  return s;
}

namespace detail {

void checkQuiltTarget(const cv::Mat& ex, const cv::Mat& target, int overlap_left, int overlap_top) {
  RETEX_CHECK_INPUT(target.type() == CV_32FC3 && target.rows == target.cols && target.rows >= 1 &&
                        target.rows <= std::min(ex.rows, ex.cols),
                    "target", "the target must be a square CV_32FC3 block that fits in the exemplar");
  RETEX_CHECK_INPUT(overlap_left >= 0 && overlap_top >= 0 && overlap_left <= target.rows && overlap_top <= target.rows,
                    "overlap", "overlaps must be in [0, block]");
}

cv::Mat quiltExemplar(const cv::Mat& exemplar) {
  RETEX_CHECK_INPUT(!exemplar.empty(), "exemplar", "the exemplar is empty");
  RETEX_CHECK_INPUT(exemplar.channels() == 3 || exemplar.channels() == 4, "exemplar",
                    "the exemplar must be RGB or RGBA, got {} channels", exemplar.channels());
  cv::Mat f = cl::toFloatMat(exemplar);
  if (f.channels() == 4) {
    cv::Mat rgb(f.size(), CV_32FC3);
    const int from_to[] = {0, 0, 1, 1, 2, 2};
    cv::mixChannels(&f, 1, &rgb, 1, from_to, 3);
    f = rgb;
  }
  return f.isContinuous() ? f : f.clone();
}

namespace {
float pixelError(const cv::Vec3f& a, const cv::Vec3f& b) {
  const float d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
  return (d0 * d0 + d1 * d1) + d2 * d2;
}
}  // namespace

QuiltResult quiltWith(const cv::Mat& ex, cv::Size size, const QuiltOptions& options, const QuiltErrorFn& errorFn) {
  const QuiltGeometry g = quiltGeometry(ex.size(), options);
  RETEX_CHECK_INPUT(size.width >= 1 && size.height >= 1 && size.width <= 16384 && size.height <= 16384, "size",
                    "output size {}x{} must be 1..16384 on each side", size.width, size.height);
  const int B = g.block, ov = g.overlap, step = g.step();
  auto blocksFor = [&](int n) { return n <= B ? 1 : (n - B + step - 1) / step + 1; };
  const int nbx = blocksFor(size.width), nby = blocksFor(size.height);
  const int cw = (nbx - 1) * step + B, ch = (nby - 1) * step + B;
  cv::Mat canvas(ch, cw, CV_32FC3, cv::Scalar::all(0));
  cv::Mat source(ch, cw, CV_32SC2, cv::Scalar::all(0));
  const int ncx = ex.cols - B + 1, ncy = ex.rows - B + 1;
  Rng rng(options.seed);
  QuiltResult result;
  result.geometry = g;
  result.blocks.reserve(std::size_t(nbx) * nby);
  cv::Mat target(B, B, CV_32FC3), keep(B, B, CV_8UC1);
  // How often each exemplar pixel has been copied into the output, and how many output
  // pixels each exemplar offset (mod the exemplar size) holds.
  cv::Mat coverage = cv::Mat::zeros(ex.size(), CV_32FC1), coverage_sat;
  std::vector<double> offset_count(ex.total(), 0.0);
  auto offsetIndex = [&](int dx, int dy) {
    return std::size_t((dy % ex.rows + ex.rows) % ex.rows) * std::size_t(ex.cols) + std::size_t((dx % ex.cols + ex.cols) % ex.cols);
  };
  for (int by = 0; by < nby; ++by)
    for (int bx = 0; bx < nbx; ++bx) {
      const int x0 = bx * step, y0 = by * step;
      const int ol = bx > 0 ? ov : 0, ot = by > 0 ? ov : 0;
      int ex0 = 0, ey0 = 0;
      if (ol == 0 && ot == 0) {
        ex0 = rng.uniformInt(0, ncx - 1);
        ey0 = rng.uniformInt(0, ncy - 1);
      } else {
        canvas(cv::Rect(x0, y0, B, B)).copyTo(target);
        const cv::Mat err = errorFn(target, ol, ot);
        float best = std::numeric_limits<float>::infinity();
        for (int y = 0; y < ncy; ++y) {
          const float* row = err.ptr<float>(y);
          for (int x = 0; x < ncx; ++x) best = std::min(best, row[x]);
        }
        const double n_values = 3.0 * (double(ot) * B + double(ol) * (B - ot));
        const double floor = double(options.error_floor) * options.error_floor * n_values;
        const double limit = (1.0 + options.tolerance) * std::max(double(best), floor);
        // A position whose exemplar offset (mod the exemplar size) already has so many
        // output pixels that this block would take it past max_offset_share is left out.
        const double offset_cap = double(options.max_offset_share) * double(size.area()) - double(B) * B;
        auto overCap = [&](int cx, int cy) {
          return options.max_offset_share < 1.0f && offset_count[offsetIndex(cx - x0, cy - y0)] > offset_cap;
        };
        std::vector<int> cand;
        for (int y = 0; y < ncy; ++y) {
          const float* row = err.ptr<float>(y);
          for (int x = 0; x < ncx; ++x)
            if (double(row[x]) <= limit && !overCap(x, y)) cand.push_back(y * ncx + x);
        }
        if (cand.empty()) {  // every candidate is over the cap: the best position that is not
          int bi = -1;
          float be = std::numeric_limits<float>::infinity();
          for (int y = 0; y < ncy; ++y) {
            const float* row = err.ptr<float>(y);
            for (int x = 0; x < ncx; ++x)
              if (!overCap(x, y) && (bi < 0 || row[x] < be)) {
                bi = y * ncx + x;
                be = row[x];
              }
          }
          if (bi < 0)  // (cannot happen with max_offset_share >= 1 / blocks; kept for safety)
            for (int y = 0; y < ncy && bi < 0; ++y)
              for (int x = 0; x < ncx; ++x)
                if (double(err.ptr<float>(y)[x]) <= limit) {
                  bi = y * ncx + x;
                  break;
                }
          cand.push_back(bi);
        }
        if (options.prefer_unused && cand.size() > 1) {
          // Keep the candidates whose block has been copied least so far (sum of the
          // exemplar's use counts over the block, within usage_slack * block² of the
          // least), then draw among them.
          cv::integral(coverage, coverage_sat, CV_64F);
          std::vector<double> used(cand.size());
          double least = std::numeric_limits<double>::infinity();
          for (std::size_t c = 0; c < cand.size(); ++c) {
            const int cx = cand[c] % ncx, cy = cand[c] / ncx;
            used[c] = coverage_sat.at<double>(cy + B, cx + B) - coverage_sat.at<double>(cy, cx + B) -
                      coverage_sat.at<double>(cy + B, cx) + coverage_sat.at<double>(cy, cx);
            least = std::min(least, used[c]);
          }
          std::size_t n = 0;
          for (std::size_t c = 0; c < cand.size(); ++c)
            if (used[c] <= least + double(options.usage_slack) * B * B) cand[n++] = cand[c];
          cand.resize(n);
        }
        const int pick = cand[std::size_t(rng.uniformInt(0, int(cand.size()) - 1))];
        ex0 = pick % ncx;
        ey0 = pick / ncx;
      }
      // Minimum-error boundary cut: keep = 1 where the old output stays.
      keep.setTo(0);
      const cv::Mat eb = ex(cv::Rect(ex0, ey0, B, B));
      if (ol > 0) {
        cv::Mat e(B, ol, CV_32FC1);
        for (int y = 0; y < B; ++y)
          for (int x = 0; x < ol; ++x) e.at<float>(y, x) = pixelError(eb.at<cv::Vec3f>(y, x), target.at<cv::Vec3f>(y, x));
        const std::vector<int> path = minimumErrorCut(e);
        for (int y = 0; y < B; ++y)
          for (int x = 0; x < path[std::size_t(y)]; ++x) keep.at<uchar>(y, x) = 1;
      }
      if (ot > 0) {
        cv::Mat e(B, ot, CV_32FC1);  // transposed: one row per block column
        for (int x = 0; x < B; ++x)
          for (int y = 0; y < ot; ++y) e.at<float>(x, y) = pixelError(eb.at<cv::Vec3f>(y, x), target.at<cv::Vec3f>(y, x));
        const std::vector<int> path = minimumErrorCut(e);
        for (int x = 0; x < B; ++x)
          for (int y = 0; y < path[std::size_t(x)]; ++y) keep.at<uchar>(y, x) = 1;
      }
      for (int y = 0; y < B; ++y) {
        cv::Vec3f* out = canvas.ptr<cv::Vec3f>(y0 + y) + x0;
        cv::Vec2i* src = source.ptr<cv::Vec2i>(y0 + y) + x0;
        const cv::Vec3f* in = eb.ptr<cv::Vec3f>(y);
        const uchar* k = keep.ptr<uchar>(y);
        for (int x = 0; x < B; ++x)
          if (!k[x]) {
            out[x] = in[x];
            src[x] = {ex0 + x, ey0 + y};
            if (x0 + x < size.width && y0 + y < size.height) {  // (the canvas' margin is cropped away)
              coverage.at<float>(ey0 + y, ex0 + x) += 1.0f;
              offset_count[offsetIndex(ex0 - x0, ey0 - y0)] += 1.0;
            }
          }
      }
      result.blocks.push_back({x0, y0, ex0, ey0});
    }
  result.image = canvas(cv::Rect(0, 0, size.width, size.height)).clone();
  result.source = source(cv::Rect(0, 0, size.width, size.height)).clone();
  return result;
}

}  // namespace detail

namespace {

// CV_32FC3 -> one CV_32FC1 of 3 stacked planes (R, G, B), as the kernel reads them.
cv::Mat planar(const cv::Mat& rgb) {
  cv::Mat out(rgb.rows * 3, rgb.cols, CV_32FC1);
  std::vector<cv::Mat> planes{out.rowRange(0, rgb.rows), out.rowRange(rgb.rows, 2 * rgb.rows),
                              out.rowRange(2 * rgb.rows, 3 * rgb.rows)};
  cv::split(rgb, planes);
  return out;
}

struct DeviceQuilt {
  cl::Context* ctx = nullptr;
  cl::Buffer ex, tgt, err;
  int ew = 0, eh = 0, block = 0;
  ::cl::Kernel kernel;

  DeviceQuilt(cl::Context& c, const cv::Mat& exemplar, int b) : ctx(&c), ew(exemplar.cols), eh(exemplar.rows), block(b) {
    // 16 floats of padding: a run's last lanes may read past the last row (kernels/synth/quilt.cl).
    ex = cl::Buffer(c, (exemplar.total() * 3 + 16) * sizeof(float));
    ex.write(planar(exemplar).data, exemplar.total() * 3 * sizeof(float));
    tgt = cl::Buffer(c, std::size_t(b) * b * 3 * sizeof(float));
    err = cl::Buffer(c, std::size_t(ew - b + 1) * (eh - b + 1) * sizeof(float));
    kernel = c.kernel("synth/quilt", "quilt_overlap_ssd");
  }
  cv::Mat operator()(const cv::Mat& target, int ol, int ot) {
    RETEX_CHECK(target.type() == CV_32FC3 && target.rows == block && target.cols == block && target.isContinuous(),
                "quiltErrorMap: target must be a continuous CV_32FC3 block");
    const int nx = ew - block + 1, ny = eh - block + 1;
    tgt.write(planar(target).data, tgt.bytes());
    ctx->run(kernel, {std::size_t((nx + 15) / 16), std::size_t(ny)}, ex, ew, eh, tgt, block, ol, ot, err, nx, ny);
    cv::Mat out(ny, nx, CV_32FC1);
    err.read(out.data, err.bytes());
    return out;
  }
};

}  // namespace

cv::Mat quiltErrorMap(cl::Context& ctx, const cv::Mat& exemplar, const cv::Mat& target, int overlap_left,
                      int overlap_top) {
  const cv::Mat ex = detail::quiltExemplar(exemplar);
  detail::checkQuiltTarget(ex, target, overlap_left, overlap_top);
  DeviceQuilt d(ctx, ex, target.rows);
  return d(target.isContinuous() ? target : target.clone(), overlap_left, overlap_top);
}

QuiltResult quilt(cl::Context& ctx, const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options) {
  const cv::Mat ex = detail::quiltExemplar(exemplar);
  const QuiltGeometry g = quiltGeometry(ex.size(), options);
  DeviceQuilt d(ctx, ex, g.block);
  return detail::quiltWith(ex, size, options, [&](const cv::Mat& t, int ol, int ot) { return d(t, ol, ot); });
}

}  // namespace retex
