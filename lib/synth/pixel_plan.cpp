// Host-side precomputation shared by the pixel-synthesis kernel wrapper and its twin:
// exemplar pyramid in Lab, per-level neighbourhood shapes, rotated exemplar
// neighbourhoods, PCA bases, k-coherence similarity sets, control bins and frames.
// Also the level loop both backends run (detail::runPixelSynth).
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "cl/device_image.h"
#include "imgproc/color.h"
#include "imgproc/pyramid.h"
#include "synth/pixel.h"

namespace retex {

PixelNeighborhood parsePixelNeighborhood(const std::string& name, const std::string& what) {
  if (name == "square") return PixelNeighborhood::Square;
  if (name == "lshaped" || name == "l-shaped" || name == "causal") return PixelNeighborhood::LShaped;
  if (name == "rect5x3" || name == "5x3") return PixelNeighborhood::Rect5x3;
  throw InvalidArgument(fmt::format("unknown neighbourhood shape '{}' (square, lshaped, rect5x3)", name), what);
}

const char* pixelNeighborhoodName(PixelNeighborhood shape) {
  switch (shape) {
    case PixelNeighborhood::Square: return "square";
    case PixelNeighborhood::LShaped: return "lshaped";
    case PixelNeighborhood::Rect5x3: return "rect5x3";
  }
  return "?";
}

void PixelSynthOptions::check() const {
  RETEX_CHECK_ARG(levels >= 1 && levels <= 8, "levels", "levels must be in [1, 8], got {}", levels);
  RETEX_CHECK_ARG(neighborhood >= 3 && neighborhood <= 9 && neighborhood % 2 == 1, "neighborhood",
                  "neighborhood must be odd and in [3, 9], got {}", neighborhood);
  RETEX_CHECK_ARG(coarse_neighborhood >= 3 && coarse_neighborhood <= 9 && coarse_neighborhood % 2 == 1,
                  "coarse_neighborhood", "coarse_neighborhood must be odd and in [3, 9], got {}", coarse_neighborhood);
  RETEX_CHECK_ARG(passes >= 0 && passes <= 16, "passes", "passes must be in [0, 16], got {}", passes);
  RETEX_CHECK_ARG(coarse_passes >= 1 && coarse_passes <= 32, "coarse_passes", "coarse_passes must be in [1, 32], got {}",
                  coarse_passes);
  RETEX_CHECK_ARG(sub_grid >= 1 && sub_grid <= 4, "sub_grid", "sub_grid must be in [1, 4], got {}", sub_grid);
  RETEX_CHECK_ARG(k >= 1 && k <= 16, "k", "k must be in [1, 16], got {}", k);
  RETEX_CHECK_ARG(pca_dims == 4 || pca_dims == 8 || pca_dims == 12 || pca_dims == 16, "pca_dims",
                  "pca_dims must be 4, 8, 12 or 16, got {}", pca_dims);
  RETEX_CHECK_ARG(random_candidates >= 0 && random_candidates <= 8, "random_candidates",
                  "random_candidates must be in [0, 8], got {}", random_candidates);
  RETEX_CHECK_ARG(std::isfinite(jitter) && jitter >= 0.0f && jitter <= 8.0f, "jitter",
                  "jitter must be in [0, 8], got {}", jitter);
  RETEX_CHECK_ARG(min_separation >= 0 && min_separation <= 16, "min_separation",
                  "min_separation must be in [0, 16], got {}", min_separation);
  RETEX_CHECK_ARG(std::isfinite(init_block) && init_block >= 0.0f && init_block <= 1.0f, "init_block",
                  "init_block must be in [0, 1], got {}", init_block);
  RETEX_CHECK_ARG(std::isfinite(kappa) && kappa >= 0.0f && kappa <= 100.0f, "kappa", "kappa must be in [0, 100], got {}",
                  kappa);
  RETEX_CHECK_ARG(control_bins >= 1 && control_bins <= 256, "control_bins", "control_bins must be in [1, 256], got {}",
                  control_bins);
}

namespace detail {

namespace {

// Exact k nearest neighbours in a small dimension (kd-tree, median splits).
class KdTree {
 public:
  KdTree(const float* points, int dims, std::vector<int> ids) : p_(points), d_(dims), idx_(std::move(ids)) {
    if (!idx_.empty()) build(0, int(idx_.size()));
  }

  // Up to n nearest points to q (ascending distance, ties by id) that `accept`, visiting at
  // most max_leaves leaves (nearest side first): approximate beyond that, deterministic.
  template <typename Accept>
  std::vector<std::pair<float, int>> nearest(const float* q, int n, Accept accept, int max_leaves) const {
    std::vector<std::pair<float, int>> heap;  // max-heap
    int leaves = max_leaves;
    if (!idx_.empty()) search(0, q, n, heap, accept, leaves);
    std::sort_heap(heap.begin(), heap.end());
    return heap;
  }

 private:
  struct Node {
    int lo, hi, dim = -1, left = -1, right = -1;
    float split = 0;
  };

  int build(int lo, int hi) {
    const int id = int(nodes_.size());
    nodes_.push_back({lo, hi});
    if (hi - lo <= 8) return id;
    int best = 0;
    float spread = -1;
    for (int d = 0; d < d_; ++d) {
      float mn = std::numeric_limits<float>::max(), mx = -mn;
      for (int i = lo; i < hi; ++i) {
        const float v = p_[std::size_t(idx_[i]) * d_ + d];
        mn = std::min(mn, v);
        mx = std::max(mx, v);
      }
      if (mx - mn > spread) {
        spread = mx - mn;
        best = d;
      }
    }
    const int mid = (lo + hi) / 2;
    std::nth_element(idx_.begin() + lo, idx_.begin() + mid, idx_.begin() + hi, [&](int a, int b) {
      const float va = p_[std::size_t(a) * d_ + best], vb = p_[std::size_t(b) * d_ + best];
      return va < vb || (va == vb && a < b);
    });
    const float split = p_[std::size_t(idx_[mid]) * d_ + best];
    const int l = build(lo, mid), r = build(mid, hi);
    nodes_[id].dim = best;
    nodes_[id].split = split;
    nodes_[id].left = l;
    nodes_[id].right = r;
    return id;
  }

  template <typename Accept>
  void search(int node, const float* q, int n, std::vector<std::pair<float, int>>& heap, Accept& accept,
              int& leaves) const {
    const Node& nd = nodes_[node];
    if (nd.dim < 0) {
      --leaves;
      for (int i = nd.lo; i < nd.hi; ++i) {
        const int id = idx_[i];
        if (!accept(id)) continue;
        const float* p = p_ + std::size_t(id) * d_;
        float s = 0;
        for (int d = 0; d < d_; ++d) s += (p[d] - q[d]) * (p[d] - q[d]);
        const std::pair<float, int> e{s, id};
        if (int(heap.size()) < n) {
          heap.push_back(e);
          std::push_heap(heap.begin(), heap.end());
        } else if (e < heap.front()) {
          std::pop_heap(heap.begin(), heap.end());
          heap.back() = e;
          std::push_heap(heap.begin(), heap.end());
        }
      }
      return;
    }
    const float diff = q[nd.dim] - nd.split;
    const int first = diff < 0 ? nd.left : nd.right, second = diff < 0 ? nd.right : nd.left;
    search(first, q, n, heap, accept, leaves);
    if (leaves > 0 && (int(heap.size()) < n || diff * diff <= heap.front().first))
      search(second, q, n, heap, accept, leaves);
  }

  const float* p_;
  int d_;
  std::vector<int> idx_;
  std::vector<Node> nodes_;
};

cv::Mat toRgb3(const cv::Mat& exemplar) {
  RETEX_CHECK_INPUT(!exemplar.empty(), "exemplar", "the exemplar is empty");
  cv::Mat f = cl::toFloatMat(exemplar);
  RETEX_CHECK_INPUT(f.channels() == 1 || f.channels() == 3 || f.channels() == 4, "exemplar",
                    "the exemplar must have 1, 3 or 4 channels, got {}", f.channels());
  if (f.channels() == 1) cv::cvtColor(f, f, cv::COLOR_GRAY2RGB);
  if (f.channels() == 4) cv::cvtColor(f, f, cv::COLOR_RGBA2RGB);
  cv::Mat c;
  cv::min(cv::max(f, 0.0), 1.0, c);
  return c;
}

// Neighbourhood offsets in the canonical frame.
std::vector<cv::Vec2f> shapeOffsets(PixelNeighborhood shape, int side) {
  std::vector<cv::Vec2f> o;
  const int r = side / 2;
  if (shape == PixelNeighborhood::Rect5x3) {
    // 5 along the layers (canonical y, perpendicular to the frame direction), 3 across.
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -1; dx <= 1; ++dx) o.push_back({float(dx), float(dy)});
    return o;
  }
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) o.push_back({float(dx), float(dy)});
  return o;
}

// Bilinear sample of a CV_32FC3 image with clamped coordinates.
cv::Vec3f bilinear(const cv::Mat& m, float x, float y) {
  x = std::clamp(x, 0.0f, float(m.cols - 1));
  y = std::clamp(y, 0.0f, float(m.rows - 1));
  const int x0 = int(x), y0 = int(y), x1 = std::min(x0 + 1, m.cols - 1), y1 = std::min(y0 + 1, m.rows - 1);
  const float fx = x - float(x0), fy = y - float(y0);
  const cv::Vec3f a = m.at<cv::Vec3f>(y0, x0), b = m.at<cv::Vec3f>(y0, x1), c = m.at<cv::Vec3f>(y1, x0),
                  d = m.at<cv::Vec3f>(y1, x1);
  return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
}

// (cos, sin) of the gradient direction of a control map (0 angle where it is flat).
std::vector<cv::Vec2f> gradientFrames(const cv::Mat& control) {
  cv::Mat gx, gy;
  cv::Sobel(control, gx, CV_32F, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
  cv::Sobel(control, gy, CV_32F, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
  std::vector<cv::Vec2f> f(control.total());
  for (int y = 0; y < control.rows; ++y)
    for (int x = 0; x < control.cols; ++x) {
      const float a = gx.at<float>(y, x), b = gy.at<float>(y, x), n = std::sqrt(a * a + b * b);
      f[std::size_t(y) * control.cols + x] = n > 1e-6f ? cv::Vec2f(a / n, b / n) : cv::Vec2f(1, 0);
    }
  return f;
}

int binOf(float v, int bins) { return std::clamp(int(std::floor(v * float(bins))), 0, bins - 1); }

cv::Mat resizeArea(const cv::Mat& m, cv::Size s) {
  if (m.size() == s) return m.clone();
  cv::Mat r;
  cv::resize(m, r, s, 0, 0, cv::INTER_AREA);
  return r;
}

void checkInputs(const PixelSynthInputs& in, cv::Size ex, cv::Size size) {
  RETEX_CHECK_INPUT(in.exemplar_control.empty() == in.target_control.empty(),
                    in.exemplar_control.empty() ? "exemplar_control" : "target_control",
                    "give both an exemplar and a target control map, or neither");
  if (!in.exemplar_control.empty()) {
    RETEX_CHECK_INPUT(in.exemplar_control.type() == CV_32FC1 && in.exemplar_control.size() == ex, "exemplar_control",
                      "the exemplar control map must be one float channel of the exemplar's size {}x{}, got {}x{}x{}",
                      ex.width, ex.height, in.exemplar_control.cols, in.exemplar_control.rows,
                      in.exemplar_control.channels());
    RETEX_CHECK_INPUT(in.target_control.type() == CV_32FC1 && in.target_control.size() == size, "target_control",
                      "the target control map must be one float channel of the output size {}x{}, got {}x{}x{}",
                      size.width, size.height, in.target_control.cols, in.target_control.rows,
                      in.target_control.channels());
    RETEX_CHECK_INPUT(cv::checkRange(in.exemplar_control) && cv::checkRange(in.target_control), "control",
                      "control maps must be finite");
  }
  if (!in.orientation.empty()) {
    RETEX_CHECK_INPUT((in.orientation.type() == CV_32FC1 || in.orientation.type() == CV_32FC2) &&
                          in.orientation.size() == size,
                      "orientation",
                      "the orientation field must be 1 (angle) or 2 (direction) float channels of the output size "
                      "{}x{}, got {}x{}x{}",
                      size.width, size.height, in.orientation.cols, in.orientation.rows, in.orientation.channels());
    RETEX_CHECK_INPUT(cv::checkRange(in.orientation), "orientation", "the orientation field must be finite");
  }
  if (!in.exemplar_mask.empty())
    RETEX_CHECK_INPUT(in.exemplar_mask.type() == CV_8UC1 && in.exemplar_mask.size() == ex, "exemplar_mask",
                      "the exemplar mask must be one 8-bit channel of the exemplar's size {}x{}, got {}x{}x{}", ex.width,
                      ex.height, in.exemplar_mask.cols, in.exemplar_mask.rows, in.exemplar_mask.channels());
  if (!in.target_mask.empty()) {
    RETEX_CHECK_INPUT(in.target_mask.type() == CV_8UC1 && in.target_mask.size() == size, "target_mask",
                      "the target mask must be one 8-bit channel of the output size {}x{}, got {}x{}x{}", size.width,
                      size.height, in.target_mask.cols, in.target_mask.rows, in.target_mask.channels());
    RETEX_CHECK_INPUT(cv::countNonZero(in.target_mask) > 0, "target_mask", "the target mask is empty");
  }
}

// An exemplar mask at a pyramid level's size: a pixel is inside when the nearest full-resolution
// pixel of its area is (nearest-neighbour decimation of the mask).
cv::Mat maskAt(const cv::Mat& mask, cv::Size s) {
  if (mask.size() == s) return mask;
  cv::Mat r;
  cv::resize(mask, r, s, 0, 0, cv::INTER_NEAREST);
  return r;
}

}  // namespace

PixelPlan buildPixelPlan(const cv::Mat& exemplar, cv::Size size, const PixelSynthOptions& o,
                         const PixelSynthInputs& in) {
  o.check();
  RETEX_CHECK_INPUT(size.width >= 1 && size.height >= 1 && size.width <= 16384 && size.height <= 16384, "size",
                    "output size must be 1..16384 on each side, got {}x{}", size.width, size.height);
  checkInputs(in, toRgb3(exemplar).size(), size);
  return attachPixelTarget(buildPixelExemplarPlan(exemplar, o, in), size, o, in);
}

PixelPlan buildPixelExemplarPlan(const cv::Mat& exemplar, const PixelSynthOptions& o, const PixelSynthInputs& in) {
  o.check();
  const cv::Mat rgb = toRgb3(exemplar);
  RETEX_CHECK_INPUT(in.exemplar_control.empty() ||
                        (in.exemplar_control.type() == CV_32FC1 && in.exemplar_control.size() == rgb.size() &&
                         cv::checkRange(in.exemplar_control)),
                    "exemplar_control", "the exemplar control map must be one finite float channel of the exemplar's size {}x{}",
                    rgb.cols, rgb.rows);
  RETEX_CHECK_INPUT(in.exemplar_mask.empty() || (in.exemplar_mask.type() == CV_8UC1 && in.exemplar_mask.size() == rgb.size()),
                    "exemplar_mask", "the exemplar mask must be one 8-bit channel of the exemplar's size {}x{}", rgb.cols,
                    rgb.rows);
  PyramidOptions po;
  po.levels = o.levels;
  po.min_size = 1;
  const std::vector<cv::Mat> ex_pyr = ref::gaussianPyramid(rgb, po);
  RETEX_CHECK_INPUT(int(ex_pyr.size()) == o.levels, "exemplar", "the exemplar is too small for {} levels", o.levels);
  const cv::Size coarsest = ex_pyr.back().size();
  RETEX_CHECK_INPUT(std::min(coarsest.width, coarsest.height) >= o.coarse_neighborhood, "exemplar",
                    "the exemplar {}x{} is too small for {} levels: its coarsest level {}x{} is smaller than the {}x{} "
                    "neighbourhood (use fewer levels)",
                    rgb.cols, rgb.rows, o.levels, coarsest.width, coarsest.height, o.coarse_neighborhood,
                    o.coarse_neighborhood);

  PixelPlan plan;
  plan.k = o.k;
  const bool maps = !in.exemplar_control.empty();
  const bool ex_mask = !in.exemplar_mask.empty();
  plan.control = maps || ex_mask;
  plan.maps = maps;
  plan.exemplar_mask = ex_mask;
  plan.orientation = !in.orientation.empty();
  plan.exemplar_size = rgb.size();
  plan.control_bins = maps ? o.control_bins : 1;
  const bool ex_rot = maps && o.rotate_by_control;
  plan.frames = plan.orientation || ex_rot;
  std::vector<cv::Mat> ctl_pyr;
  if (maps) ctl_pyr = ref::gaussianPyramid(in.exemplar_control, po);
  const int n_bins = plan.control_bins;

  for (int l = 0; l < o.levels; ++l) {
    PixelLevelPlan L;
    L.ex_size = ex_pyr[l].size();
    L.ex_rgb = ex_pyr[l];
    const bool coarsest_level = l == o.levels - 1;
    const int side = coarsest_level ? o.coarse_neighborhood : o.neighborhood;
    const PixelNeighborhood shape = coarsest_level || o.shape == PixelNeighborhood::LShaped ? PixelNeighborhood::Square
                                                                                            : o.shape;
    L.offsets = shapeOffsets(shape, side);
    const int n = int(L.offsets.size()), len = 3 * n;
    int reach = 0;
    for (const auto& v : L.offsets) reach = std::max(reach, int(std::max(std::abs(v[0]), std::abs(v[1]))));
    L.margin = std::min(reach, (std::min(L.ex_size.width, L.ex_size.height) - 1) / 2);
    const int ew = L.ex_size.width, eh = L.ex_size.height;
    const std::size_t en = std::size_t(ew) * eh;

    const cv::Mat lab = ref::convertColor(ex_pyr[l], ColorConversion::RgbToLab);
    L.ex_lab.resize(en);
    for (int y = 0; y < eh; ++y)
      for (int x = 0; x < ew; ++x) {
        const cv::Vec3f v = lab.at<cv::Vec3f>(y, x);
        L.ex_lab[std::size_t(y) * ew + x] = {v[0], v[1], v[2], 0.0f};
      }

    // Frames.
    const cv::Mat emask = ex_mask ? maskAt(in.exemplar_mask, L.ex_size) : cv::Mat();
    if (plan.control) {
      L.ex_bin.resize(en);
      for (int y = 0; y < eh; ++y)
        for (int x = 0; x < ew; ++x)
          L.ex_bin[std::size_t(y) * ew + x] = ex_mask && !emask.at<unsigned char>(y, x) ? -1
                                              : maps ? binOf(ctl_pyr[l].at<float>(y, x), n_bins)
                                                     : 0;
      if (ex_rot) L.ex_frame = gradientFrames(ctl_pyr[l]);
    }
    if (plan.frames && L.ex_frame.empty()) L.ex_frame.assign(en, cv::Vec2f(1, 0));

    // Valid exemplar centres.
    std::vector<int> valid;
    for (int y = L.margin; y < eh - L.margin; ++y)
      for (int x = L.margin; x < ew - L.margin; ++x)
        if (!ex_mask || emask.at<unsigned char>(y, x)) valid.push_back(y * ew + x);
    RETEX_CHECK_INPUT(!valid.empty(), "exemplar_mask",
                      "the exemplar mask leaves no valid exemplar pixel at pyramid level {} ({}x{}): use fewer levels or a "
                      "larger mask", l, ew, eh);

    // Raw neighbourhood vectors of the exemplar (rotated by its frame, bilinear).
    std::vector<float> raw(en * len);
    for (int y = 0; y < eh; ++y)
      for (int x = 0; x < ew; ++x) {
        const std::size_t i = std::size_t(y) * ew + x;
        const cv::Vec2f f = L.ex_frame.empty() ? cv::Vec2f(1, 0) : L.ex_frame[i];
        for (int j = 0; j < n; ++j) {
          const cv::Vec2f off = L.offsets[j];
          const float px = float(x) + f[0] * off[0] - f[1] * off[1], py = float(y) + f[1] * off[0] + f[0] * off[1];
          const cv::Vec3f v = L.ex_frame.empty() ? lab.at<cv::Vec3f>(std::clamp(int(py), 0, eh - 1),
                                                                      std::clamp(int(px), 0, ew - 1))
                                                 : bilinear(lab, px, py);
          for (int c = 0; c < 3; ++c) raw[i * len + 3 * j + c] = v[c];
        }
      }
    // Gaussian weights (sigma = half the side) and the mean over valid centres.
    std::vector<float> w(len);
    const float sigma = std::max(1.0f, float(side) / 2.0f);
    for (int j = 0; j < n; ++j) {
      const float d2 = L.offsets[j].dot(L.offsets[j]);
      for (int c = 0; c < 3; ++c) w[3 * j + c] = std::sqrt(std::exp(-d2 / (2 * sigma * sigma)));
    }
    std::vector<double> mean(len, 0.0);
    for (int i : valid)
      for (int j = 0; j < len; ++j) mean[j] += raw[std::size_t(i) * len + j];
    L.mean.resize(len);
    for (int j = 0; j < len; ++j) L.mean[j] = float(mean[j] / double(valid.size()));
    // PCA of the weighted, centred vectors (at most ~8k rows sampled).
    const int dims = std::min(o.pca_dims, len);
    L.dims = o.pca_dims;
    const std::size_t stride = std::max<std::size_t>(1, valid.size() / 4096);
    const int rows = int((valid.size() + stride - 1) / stride);
    cv::Mat data(rows, len, CV_32F);
    for (int r = 0; r < rows; ++r) {
      const std::size_t i = std::size_t(valid[std::size_t(r) * stride]);
      for (int j = 0; j < len; ++j) data.at<float>(r, j) = w[j] * (raw[i * len + j] - L.mean[j]);
    }
    cv::Mat basis;  // dims x len
    if (rows >= 2) {
      cv::PCA pca(data, cv::Mat::zeros(1, len, CV_32F), cv::PCA::DATA_AS_ROW, dims);
      basis = pca.eigenvectors;
    }
    L.projection.assign(std::size_t(len) * L.dims, 0.0f);
    for (int d = 0; d < basis.rows; ++d)
      for (int j = 0; j < len; ++j) L.projection[std::size_t(j) * L.dims + d] = basis.at<float>(d, j) * w[j];
    // Exemplar features: the same projection the backends apply to target neighbourhoods.
    L.ex_feat.assign(en * L.dims, 0.0f);
    for (std::size_t i = 0; i < en; ++i) {
      float* acc = &L.ex_feat[i * L.dims];
      for (int j = 0; j < len; ++j) {
        const float v = raw[i * len + j] - L.mean[j];
        const float* pr = &L.projection[std::size_t(j) * L.dims];
        for (int d = 0; d < L.dims; ++d) acc[d] += pr[d] * v;
      }
    }

    // Control bins: per-bin valid pixel lists.
    if (plan.control) {
      const int bins = n_bins;
      L.bin_start.assign(bins + 1, 0);
      for (int i : valid) ++L.bin_start[L.ex_bin[i] + 1];
      for (int b = 0; b < bins; ++b) L.bin_start[b + 1] += L.bin_start[b];
      L.bin_pixels.resize(valid.size());
      std::vector<int> fill(L.bin_start.begin(), L.bin_start.end() - 1);
      for (int i : valid) L.bin_pixels[fill[L.ex_bin[i]]++] = i;
    }

    // Similarity sets: [0] = the pixel, then its k-1 nearest valid pixels in feature space
    // (same control bin), each >= min_separation from the pixel and from earlier members.
    L.sim.resize(en * o.k);
    for (std::size_t i = 0; i < en; ++i)
      for (int j = 0; j < o.k; ++j) L.sim[i * o.k + j] = int(i);
    if (o.k > 1) {
      const int sep = o.min_separation;
      auto far_enough = [&](int a, int b) {
        return std::max(std::abs(a % ew - b % ew), std::abs(a / ew - b / ew)) >= sep;
      };
      std::vector<std::vector<int>> groups;
      if (plan.control) {
        for (std::size_t b = 0; b + 1 < L.bin_start.size(); ++b)
          groups.emplace_back(L.bin_pixels.begin() + L.bin_start[b], L.bin_pixels.begin() + L.bin_start[b + 1]);
      } else {
        groups.push_back(valid);
      }
      for (const auto& g : groups) {
        if (g.size() < 2) continue;
        KdTree tree(L.ex_feat.data(), L.dims, g);
        for (int i : g) {
          const auto nn =
              tree.nearest(&L.ex_feat[std::size_t(i) * L.dims], 3 * o.k, [&](int c) { return far_enough(c, i); }, 24);
          int m = 1;
          for (const auto& [dist, c] : nn) {
            if (m >= o.k) break;
            bool ok = true;
            for (int t = 1; t < m && ok; ++t) ok = far_enough(c, L.sim[std::size_t(i) * o.k + t]);
            if (ok) L.sim[std::size_t(i) * o.k + m++] = c;
          }
          for (const auto& [dist, c] : nn) {  // too few separated ones: fill with the nearest
            if (m >= o.k) break;
            L.sim[std::size_t(i) * o.k + m++] = c;
          }
        }
      }
    }
    plan.levels.push_back(std::move(L));
  }
  return plan;
}

PixelPlan attachPixelTarget(const PixelPlan& exemplar_plan, cv::Size size, const PixelSynthOptions& o,
                            const PixelSynthInputs& in) {
  RETEX_CHECK_INPUT(size.width >= 1 && size.height >= 1 && size.width <= 16384 && size.height <= 16384, "size",
                    "output size must be 1..16384 on each side, got {}x{}", size.width, size.height);
  RETEX_CHECK_ARG(int(exemplar_plan.levels.size()) == o.levels && exemplar_plan.k == o.k &&
                      exemplar_plan.control_bins == (exemplar_plan.maps ? o.control_bins : 1),
                  "options", "the options differ from the ones the exemplar plan was built with");
  RETEX_CHECK_ARG(exemplar_plan.maps == !in.target_control.empty() &&
                      exemplar_plan.orientation == !in.orientation.empty(),
                  "inputs", "the target control map / orientation field must be given exactly when the exemplar plan "
                  "was built with an exemplar control map / an orientation field");
  PixelSynthInputs check_in = in;  // the exemplar side was checked when the plan was built
  check_in.exemplar_control = exemplar_plan.maps ? cv::Mat(exemplar_plan.exemplar_size, CV_32FC1, cv::Scalar(0)) : cv::Mat();
  check_in.exemplar_mask = cv::Mat();
  checkInputs(check_in, exemplar_plan.exemplar_size, size);
  PixelPlan plan = exemplar_plan;
  plan.masked = !in.target_mask.empty();
  const bool maps = plan.maps, orient = plan.orientation;
  const bool ex_rot = maps && o.rotate_by_control;
  cv::Mat tmask = plan.masked ? in.target_mask : cv::Mat();  // the target mask at the current level
  cv::Mat orient_dir;  // CV_32FC2 unit directions at the output size
  if (orient) {
    if (in.orientation.channels() == 1) {
      orient_dir.create(size, CV_32FC2);
      for (int y = 0; y < size.height; ++y)
        for (int x = 0; x < size.width; ++x) {
          const float a = in.orientation.at<float>(y, x);
          orient_dir.at<cv::Vec2f>(y, x) = {std::cos(a), std::sin(a)};
        }
    } else {
      orient_dir = in.orientation.clone();
    }
  }
  cv::Size tgt = size;
  for (PixelLevelPlan& L : plan.levels) {
    L.tgt_size = tgt;
    cv::Mat tgt_ctl;
    if (plan.control) tgt_ctl = maps ? resizeArea(in.target_control, tgt) : cv::Mat(tgt, CV_32F, cv::Scalar(0.0f));
    if (plan.masked) {
      L.tgt_mask.resize(tgt.area());
      for (int y = 0; y < tgt.height; ++y)
        for (int x = 0; x < tgt.width; ++x) L.tgt_mask[std::size_t(y) * tgt.width + x] = tmask.at<unsigned char>(y, x) ? 1 : 0;
    }
    if (plan.frames) {
      L.tgt_frame.assign(tgt.area(), cv::Vec2f(1, 0));
      std::vector<cv::Vec2f> g;
      if (ex_rot) g = gradientFrames(tgt_ctl);
      cv::Mat od;
      if (orient) od = resizeArea(orient_dir, tgt);
      for (int y = 0; y < tgt.height; ++y)
        for (int x = 0; x < tgt.width; ++x) {
          const std::size_t i = std::size_t(y) * tgt.width + x;
          float a = 0;
          if (ex_rot) a += std::atan2(g[i][1], g[i][0]);
          if (orient) {
            const cv::Vec2f d = od.at<cv::Vec2f>(y, x);
            if (d[0] * d[0] + d[1] * d[1] > 1e-12f) a += std::atan2(d[1], d[0]);
          }
          L.tgt_frame[i] = {std::cos(a), std::sin(a)};
        }
    }
    // Target bins mapped to the nearest non-empty exemplar bin.
    if (plan.control) {
      const int bins = plan.control_bins;
      std::vector<int> remap(bins);
      for (int b = 0; b < bins; ++b) {
        int best = -1;
        for (int d = 0; d < bins && best < 0; ++d)
          for (int c : {b - d, b + d})
            if (best < 0 && c >= 0 && c < bins && L.bin_start[c + 1] > L.bin_start[c]) best = c;
        remap[b] = best;
      }
      L.tgt_bin.resize(tgt.area());
      for (int y = 0; y < tgt.height; ++y)
        for (int x = 0; x < tgt.width; ++x)
          L.tgt_bin[std::size_t(y) * tgt.width + x] = remap[binOf(tgt_ctl.at<float>(y, x), bins)];
    }
    const cv::Size next = pyrDownSize(tgt);
    if (plan.masked) {  // a coarser pixel is inside when any of its children is
      cv::Mat down(next, CV_8UC1, cv::Scalar(0));
      for (int y = 0; y < tgt.height; ++y)
        for (int x = 0; x < tgt.width; ++x)
          if (tmask.at<unsigned char>(y, x)) down.at<unsigned char>(std::min(y / 2, next.height - 1), std::min(x / 2, next.width - 1)) = 1;
      tmask = down;
    }
    tgt = next;
  }
  return plan;
}

cv::Mat pixelLevelImage(const PixelLevelPlan& level, const cv::Mat& coords) {
  cv::Mat img(coords.size(), CV_32FC3);
  for (int y = 0; y < coords.rows; ++y)
    for (int x = 0; x < coords.cols; ++x) {
      const cv::Vec2i c = coords.at<cv::Vec2i>(y, x);
      img.at<cv::Vec3f>(y, x) = c[0] < 0 ? cv::Vec3f(0, 0, 0) : level.ex_rgb.at<cv::Vec3f>(c[1], c[0]);
    }
  return img;
}

namespace {
// Coordinates (-1, -1) outside the level's target mask.
cv::Mat maskedCoords(const PixelLevelPlan& L, cv::Mat c) {
  if (L.tgt_mask.empty()) return c;
  for (int y = 0; y < c.rows; ++y)
    for (int x = 0; x < c.cols; ++x)
      if (!L.tgt_mask[std::size_t(y) * c.cols + x]) c.at<cv::Vec2i>(y, x) = {-1, -1};
  return c;
}
}  // namespace

void runPixelLevel(const PixelPlan& plan, const PixelSynthOptions& o, std::uint32_t seed, PixelBackend& backend,
                   int l) {
  const int levels = int(plan.levels.size());
  int passes = o.passes;
  if (l == levels - 1) {
    const PixelLevelPlan& c = plan.levels[l];
    const int side = std::min(c.ex_size.width, c.ex_size.height) - 2 * c.margin;
    const int block = o.init_block > 0.0f ? std::max(2, int(std::lround(o.init_block * float(side)))) : 0;
    backend.init(l, seed, block);
    passes = o.coarse_passes;
  } else {
    backend.upsample(l, seed, o.jitter);
  }
  const int n_random = plan.control ? std::max(1, o.random_candidates) : o.random_candidates;
  for (int p = 0; p < passes; ++p)
    for (int s = 0; s < o.sub_grid * o.sub_grid; ++s) backend.correct(l, p, s, o.sub_grid, seed, n_random, 1.0f + o.kappa);
}

PixelLevel pixelLevelResult(const PixelPlan& plan, PixelBackend& backend, int l) {
  PixelLevel lv;
  lv.level = l;
  lv.coords = maskedCoords(plan.levels[l], backend.coords(l));
  lv.image = pixelLevelImage(plan.levels[l], lv.coords);
  lv.exemplar_size = plan.levels[l].ex_size;
  return lv;
}

PixelSynthResult runPixelSynth(const PixelPlan& plan, const PixelSynthOptions& o, std::uint32_t seed,
                               PixelBackend& backend, const PixelLevelCallback& on_level) {
  const int levels = int(plan.levels.size());
  for (int l = levels - 1; l >= 0; --l) {
    runPixelLevel(plan, o, seed, backend, l);
    if (on_level && l > 0) on_level(pixelLevelResult(plan, backend, l));
  }
  const PixelLevel fin = pixelLevelResult(plan, backend, 0);
  PixelSynthResult r;
  r.coords = fin.coords;
  r.image = fin.image;
  r.levels = levels;
  if (on_level) on_level(fin);
  return r;
}

}  // namespace detail
}  // namespace retex
