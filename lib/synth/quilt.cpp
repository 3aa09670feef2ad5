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
#include "synth/period.h"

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

QuiltOptions resolveQuiltBlock(const cv::Mat& exemplar, const QuiltOptions& options) {
  QuiltOptions o = options;
  if (options.block_size != 0 || !options.period_block || exemplar.empty()) return o;
  const int side = std::min(exemplar.cols, exemplar.rows);
  if (side < 8) return o;
  const PeriodEstimate e = detectPeriod(exemplar);
  if (!e.periodic) return o;
  const int rule = quiltGeometry(exemplar.size(), options).block;
  const int want = int(std::ceil(1.25 * double(e.extent())));
  if (want > rule) {
    o.block_size = std::min(side, want);
    if (o.overlap >= o.block_size) o.overlap = 0;
  }
  return o;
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

void checkQuiltGuideTerm(const cv::Mat& ex, int block, const QuiltGuideTerm& g) {
  RETEX_CHECK_INPUT(g.channels >= 1 && g.channels <= 4 && g.cell >= 1 && g.ncell >= 0 && g.ncell * g.cell <= block,
                    "guide", "guide term: 1-4 channels, cell >= 1 and ncell * cell <= block");
  RETEX_CHECK_INPUT(g.source_cells.type() == CV_32FC1 && g.source_cells.cols == ex.cols &&
                        g.source_cells.rows == ex.rows * g.channels,
                    "guide", "guide term: source cells must be CV_32FC1 planes of the exemplar's size");
  RETEX_CHECK_INPUT(g.target_cells.type() == CV_32FC1 && g.target_cells.cols == g.ncell &&
                        g.target_cells.rows == g.ncell * g.channels,
                    "guide", "guide term: target cells must be CV_32FC1 planes of ncell x ncell");
  RETEX_CHECK_INPUT(std::isfinite(g.weight) && g.weight >= 0.0f, "guide", "guide term: weight must be finite and >= 0");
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

cv::Mat guideSourceCells(const cv::Mat& guide, int cell) {
  const int ch = guide.channels(), w = guide.cols, h = guide.rows;
  cv::Mat out = cv::Mat::zeros(h * ch, w, CV_32FC1);
  std::vector<cv::Mat> planes;
  cv::split(guide, planes);
  const double inv = 1.0 / (double(cell) * cell);
  for (int c = 0; c < ch; ++c) {
    cv::Mat sat;
    cv::integral(planes[std::size_t(c)], sat, CV_64F);
    for (int y = 0; y + cell <= h; ++y) {
      float* o = out.ptr<float>(c * h + y);
      for (int x = 0; x + cell <= w; ++x)
        o[x] = float((sat.at<double>(y + cell, x + cell) - sat.at<double>(y, x + cell) - sat.at<double>(y + cell, x) +
                      sat.at<double>(y, x)) *
                     inv);
    }
  }
  return out;
}

cv::Mat guideTargetCells(const cv::Mat& block, int cell, int ncell) {
  const int ch = block.channels();
  cv::Mat out(ncell * ch, ncell, CV_32FC1);
  std::vector<cv::Mat> planes;
  cv::split(block, planes);
  for (int c = 0; c < ch; ++c)
    for (int i = 0; i < ncell; ++i)
      for (int j = 0; j < ncell; ++j)
        out.at<float>(c * ncell + i, j) =
            float(cv::mean(planes[std::size_t(c)](cv::Rect(j * cell, i * cell, cell, cell)))[0]);
  return out;
}

float guideSkipThreshold(const cv::Mat& guide_part, float margin) {
  if (margin < 0) return std::numeric_limits<float>::infinity();
  double lo;
  cv::minMaxLoc(guide_part, &lo, nullptr);
  return float(lo) + margin;
}

PreparedGuides prepareGuides(const QuiltGuides& guides, cv::Size exemplar, cv::Size size, const QuiltGeometry& g) {
  RETEX_CHECK_INPUT(!guides.source.empty(), "source_guide", "the source guide is empty");
  RETEX_CHECK_INPUT(!guides.target.empty(), "target_guide", "the target guide is empty");
  RETEX_CHECK_INPUT(guides.source.size() == exemplar, "source_guide", "source guide {}x{} differs from the exemplar {}x{}",
                    guides.source.cols, guides.source.rows, exemplar.width, exemplar.height);
  RETEX_CHECK_INPUT(guides.target.size() == size, "target_guide", "target guide {}x{} differs from the output {}x{}",
                    guides.target.cols, guides.target.rows, size.width, size.height);
  RETEX_CHECK_INPUT(guides.source.channels() == guides.target.channels() && guides.source.channels() <= 4,
                    "target_guide", "guides must have the same 1-4 channels ({} vs {})", guides.source.channels(),
                    guides.target.channels());
  RETEX_CHECK_ARG(std::isfinite(guides.weight) && guides.weight >= 0.0f, "guide_weight",
                  "guide weight must be finite and >= 0, got {}", guides.weight);
  RETEX_CHECK_ARG(guides.cell >= 0, "cell", "guide cell must be 0 (auto) or >= 1, got {}", guides.cell);
  PreparedGuides p;
  p.channels = guides.source.channels();
  p.cell = guides.cell > 0 ? std::min(guides.cell, g.block) : std::max(1, g.block / 8);
  p.ncell = g.block / p.cell;
  p.weight = guides.weight * float(p.cell) * float(p.cell);
  p.pixel_weight = guides.weight;
  p.skip_margin = guides.skip < 0 ? -1.0f : guides.skip * guides.weight * float(g.block) * float(g.block);
  p.source = cl::toFloatMat(guides.source);
  const int B = g.block, step = g.step();
  auto blocksFor = [&](int n) { return n <= B ? 1 : (n - B + step - 1) / step + 1; };
  const int cw = (blocksFor(size.width) - 1) * step + B, ch = (blocksFor(size.height) - 1) * step + B;
  cv::copyMakeBorder(cl::toFloatMat(guides.target), p.target, 0, ch - size.height, 0, cw - size.width,
                     cv::BORDER_REPLICATE);
  p.source_cells = guideSourceCells(p.source, p.cell);
  return p;
}

namespace {
float pixelError(const cv::Vec3f& a, const cv::Vec3f& b) {
  const float d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
  return (d0 * d0 + d1 * d1) + d2 * d2;
}
}  // namespace

QuiltResult quiltWith(const cv::Mat& ex, cv::Size size, const QuiltOptions& options, const QuiltErrorFn& errorFn,
                      const PreparedGuides* guides) {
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
        cv::Mat gpart;
        const cv::Mat tcells =
            guides ? guideTargetCells(guides->target(cv::Rect(x0, y0, B, B)), guides->cell, guides->ncell) : cv::Mat();
        const cv::Mat err = errorFn(target, ol, ot, tcells, guides ? &gpart : nullptr);
        float best = std::numeric_limits<float>::infinity();
        int best_at = 0;
        for (int y = 0; y < ncy; ++y) {
          const float* row = err.ptr<float>(y);
          for (int x = 0; x < ncx; ++x)
            if (row[x] < best) {
              best = row[x];
              best_at = y * ncx + x;
            }
        }
        // Guided: the tolerance applies to the colour (overlap) part of the best position.
        const double gbest = guides ? double(gpart.ptr<float>(best_at / ncx)[best_at % ncx]) : 0.0;
        const double obest = double(best) - gbest;
        const double n_values = 3.0 * (double(ot) * B + double(ol) * (B - ot));
        const double floor = double(options.error_floor) * options.error_floor * n_values;
        const double limit = gbest + (1.0 + options.tolerance) * std::max(obest, floor);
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
      // Guided: the per-pixel guide difference (times the weight) joins the cut's error.
      cv::Mat gcut;
      if (guides) {
        const cv::Mat gs = guides->source(cv::Rect(ex0, ey0, B, B)), gt = guides->target(cv::Rect(x0, y0, B, B));
        cv::Mat d = gs - gt;
        d = d.mul(d);
        if (guides->channels > 1) d = d.reshape(1, B * B);
        if (guides->channels > 1) cv::reduce(d, d, 1, cv::REDUCE_SUM);
        gcut = d.reshape(1, B) * double(guides->pixel_weight);
      }
      auto cutError = [&](int y, int x) {
        const float e = pixelError(eb.at<cv::Vec3f>(y, x), target.at<cv::Vec3f>(y, x));
        return guides ? e + gcut.at<float>(y, x) : e;
      };
      if (ol > 0) {
        cv::Mat e(B, ol, CV_32FC1);
        for (int y = 0; y < B; ++y)
          for (int x = 0; x < ol; ++x) e.at<float>(y, x) = cutError(y, x);
        const std::vector<int> path = minimumErrorCut(e);
        for (int y = 0; y < B; ++y)
          for (int x = 0; x < path[std::size_t(y)]; ++x) keep.at<uchar>(y, x) = 1;
      }
      if (ot > 0) {
        cv::Mat e(B, ot, CV_32FC1);  // transposed: one row per block column
        for (int x = 0; x < B; ++x)
          for (int y = 0; y < ot; ++y) e.at<float>(x, y) = cutError(y, x);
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
      if (options.on_progress) options.on_progress(result.blocks.size(), std::size_t(nbx) * nby);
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
  cl::Buffer ex, tgt, err, gsrc, gtgt, gerr;
  int ew = 0, eh = 0, block = 0, gch = 0, cell = 1, ncell = 0;
  float gw = 0, margin = -1;
  ::cl::Kernel kernel;

  // `source_cells`: guideSourceCells of the source guide (empty: unguided).
  DeviceQuilt(cl::Context& c, const cv::Mat& exemplar, int b, const cv::Mat& source_cells = {}, int channels = 0,
              int cell_ = 1, int ncell_ = 0, float weight = 0, float margin_ = -1)
      : ctx(&c), ew(exemplar.cols), eh(exemplar.rows), block(b), gch(channels), cell(cell_), ncell(ncell_), gw(weight),
        margin(margin_) {
    // 16 floats of padding: a run's last lanes may read past the last row (kernels/synth/quilt.cl).
    ex = cl::Buffer(c, (exemplar.total() * 3 + 16) * sizeof(float));
    ex.write(planar(exemplar).data, exemplar.total() * 3 * sizeof(float));
    tgt = cl::Buffer(c, std::size_t(b) * b * 3 * sizeof(float));
    err = cl::Buffer(c, std::size_t(ew - b + 1) * (eh - b + 1) * sizeof(float));
    if (gch > 0) {
      RETEX_CHECK(source_cells.type() == CV_32FC1 && source_cells.isContinuous() &&
                      source_cells.total() == exemplar.total() * std::size_t(gch),
                  "quilt: guide cells must be continuous CV_32FC1 planes of the exemplar's size");
      gsrc = cl::Buffer(c, (source_cells.total() + 16) * sizeof(float));
      gsrc.write(source_cells.data, source_cells.total() * sizeof(float));
      gtgt = cl::Buffer(c, std::size_t(std::max(1, ncell * ncell * gch)) * sizeof(float));
      gerr = cl::Buffer(c, err.bytes());
    }
    kernel = c.kernel("synth/quilt", "quilt_overlap_ssd");
  }
  cv::Mat operator()(const cv::Mat& target, int ol, int ot, const cv::Mat& tcells = {}, cv::Mat* gpart = nullptr) {
    RETEX_CHECK(target.type() == CV_32FC3 && target.rows == block && target.cols == block && target.isContinuous(),
                "quiltErrorMap: target must be a continuous CV_32FC3 block");
    const int nx = ew - block + 1, ny = eh - block + 1;
    tgt.write(planar(target).data, tgt.bytes());
    if (gch > 0) {
      RETEX_CHECK(tcells.type() == CV_32FC1 && tcells.isContinuous() && tcells.total() == std::size_t(ncell * ncell * gch),
                  "quiltErrorMap: target cells must be continuous CV_32FC1 planes of ncell x ncell");
      if (ncell > 0) gtgt.write(tcells.data, tcells.total() * sizeof(float));
      const cl::Range range{std::size_t((nx + 15) / 16), std::size_t(ny)};
      float gskip = std::numeric_limits<float>::infinity();
      if (margin >= 0) {  // first the guide parts alone, for the skip threshold
        ctx->run(kernel, range, ex, ew, eh, tgt, block, ol, ot, err, nx, ny, gsrc, gtgt, gch, cell, ncell, gw, gerr, 1,
                 gskip);
        cv::Mat g(ny, nx, CV_32FC1);
        gerr.read(g.data, gerr.bytes());
        gskip = detail::guideSkipThreshold(g, margin);
      }
      ctx->run(kernel, range, ex, ew, eh, tgt, block, ol, ot, err, nx, ny, gsrc, gtgt, gch, cell, ncell, gw, gerr, 0,
               gskip);
    } else {
      // (the guide buffers are unused with gch = 0: err stands in for them)
      ctx->run(kernel, {std::size_t((nx + 15) / 16), std::size_t(ny)}, ex, ew, eh, tgt, block, ol, ot, err, nx, ny, err,
               err, 0, 1, 0, 0.0f, err, 0, 0.0f);
    }
    cv::Mat out(ny, nx, CV_32FC1);
    err.read(out.data, err.bytes());
    if (gpart) {
      gpart->create(ny, nx, CV_32FC1);
      if (gch > 0)
        gerr.read(gpart->data, gerr.bytes());
      else
        gpart->setTo(0);
    }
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

QuiltResult quilt(cl::Context& ctx, const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options_in) {
  const cv::Mat ex = detail::quiltExemplar(exemplar);
  const QuiltOptions options = resolveQuiltBlock(ex, options_in);
  const QuiltGeometry g = quiltGeometry(ex.size(), options);
  DeviceQuilt d(ctx, ex, g.block);
  return detail::quiltWith(ex, size, options,
                           [&](const cv::Mat& t, int ol, int ot, const cv::Mat&, cv::Mat*) { return d(t, ol, ot); });
}

cv::Mat quiltErrorMap(cl::Context& ctx, const cv::Mat& exemplar, const cv::Mat& target, int overlap_left,
                      int overlap_top, const detail::QuiltGuideTerm& guide, cv::Mat* guide_part) {
  const cv::Mat ex = detail::quiltExemplar(exemplar);
  detail::checkQuiltTarget(ex, target, overlap_left, overlap_top);
  detail::checkQuiltGuideTerm(ex, target.rows, guide);
  DeviceQuilt d(ctx, ex, target.rows, guide.source_cells, guide.channels, guide.cell, guide.ncell, guide.weight,
                guide.skip_margin);
  return d(target.isContinuous() ? target : target.clone(), overlap_left, overlap_top, guide.target_cells, guide_part);
}

QuiltResult quilt(cl::Context& ctx, const cv::Mat& exemplar, cv::Size size, const QuiltOptions& options_in,
                  const QuiltGuides& guides) {
  const cv::Mat ex = detail::quiltExemplar(exemplar);
  const QuiltOptions options = resolveQuiltBlock(ex, options_in);
  const QuiltGeometry g = quiltGeometry(ex.size(), options);
  const detail::PreparedGuides pg = detail::prepareGuides(guides, ex.size(), size, g);
  DeviceQuilt d(ctx, ex, g.block, pg.source_cells, pg.channels, pg.cell, pg.ncell, pg.weight, pg.skip_margin);
  return detail::quiltWith(
      ex, size, options,
      [&](const cv::Mat& t, int ol, int ot, const cv::Mat& tc, cv::Mat* gp) { return d(t, ol, ot, tc, gp); }, &pg);
}

}  // namespace retex
