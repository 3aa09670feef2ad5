#include "pipelines/transfer/trust.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace retex::transfer {

void TrustOptions::check() const {
  RETEX_CHECK_ARG(window >= 2, "window", "window must be >= 2, got {}", window);
  RETEX_CHECK_ARG(compare_blur >= 0 && compare_blur <= 20, "compare_blur", "compare_blur must be in [0, 20], got {}",
                  compare_blur);
  RETEX_CHECK_ARG(tolerance > 0 && std::isfinite(tolerance), "tolerance", "tolerance must be > 0, got {}", tolerance);
  registration.check();
}

TrustResult trustableRegions(const std::vector<PreparedPatch>& patches, const TrustOptions& o,
                             const std::vector<double>& photo_pixels) {
  o.check();
  RETEX_CHECK_INPUT(!patches.empty(), "group", "a material group needs at least one patch");
  RETEX_CHECK_INPUT(photo_pixels.empty() || photo_pixels.size() == patches.size(), "patches",
                    "photo_pixels must be empty or have one entry per patch");
  TrustResult out;
  out.reference = 0;
  auto key = [&](int i) {
    return std::make_pair(photo_pixels.empty() ? 0.0 : photo_pixels[size_t(i)], double(patches[size_t(i)].area));
  };
  for (int i = 1; i < int(patches.size()); ++i)
    if (key(i) > key(out.reference)) out.reference = i;
  const PreparedPatch& ref = patches[out.reference];
  const int cw = ref.image.cols / o.window, ch = ref.image.rows / o.window;
  std::vector<std::vector<float>> votes(size_t(std::max(0, cw * ch)));
  cv::Mat ref_cmp = ref.image;
  if (o.compare_blur > 0) cv::GaussianBlur(ref.image, ref_cmp, cv::Size(), o.compare_blur);
  for (int j = 0; j < int(patches.size()); ++j) {
    if (j == out.reference) continue;
    Registration r = registerPair(ref, patches[j], o.registration);
    r.a = out.reference;
    r.b = j;
    out.registrations.push_back(r);
    if (!r.success) continue;
    cv::Mat warped, wmask;
    warpInto(ref, patches[j], r.transform, warped, wmask);
    if (o.compare_blur > 0) cv::GaussianBlur(warped, warped, cv::Size(), o.compare_blur);
    // Covered cells, their own shading ratios, and the pair's ratio: the median of those
    // (robust to the highlights / occluders the test is looking for).
    std::vector<std::pair<int, double>> covered;
    for (int cy = 0; cy < ch; ++cy)
      for (int cx = 0; cx < cw; ++cx) {
        const cv::Rect cell(cx * o.window, cy * o.window, o.window, o.window);
        if (cv::countNonZero(wmask(cell) & ref.mask(cell)) != cell.area()) continue;
        double ab = 0, bb = 0;
        for (int y = cell.y; y < cell.br().y; ++y)
          for (int x = cell.x; x < cell.br().x; ++x) {
            const cv::Vec3f a = ref_cmp.at<cv::Vec3f>(y, x), b = warped.at<cv::Vec3f>(y, x);
            ab += a.dot(b);
            bb += b.dot(b);
          }
        covered.push_back({cy * cw + cx, bb > 0 ? ab / bb : 0.0});
      }
    if (covered.empty()) continue;
    std::vector<double> ks;
    for (const auto& c : covered) ks.push_back(c.second);
    std::nth_element(ks.begin(), ks.begin() + ks.size() / 2, ks.end());
    const float k = float(ks[ks.size() / 2]);
    for (const auto& [index, cell_k] : covered) {
      const cv::Rect cell((index % cw) * o.window, (index / cw) * o.window, o.window, o.window);
      double diff = 0, norm = 0;
      for (int y = cell.y; y < cell.br().y; ++y)
        for (int x = cell.x; x < cell.br().x; ++x) {
          const cv::Vec3f a = ref_cmp.at<cv::Vec3f>(y, x), b = warped.at<cv::Vec3f>(y, x);
          for (int c = 0; c < 3; ++c) {
            diff += std::abs(a[c] - k * b[c]);
            norm += std::abs(a[c]);
          }
        }
      votes[size_t(index)].push_back(norm > 0 ? float(diff / norm) : 1.0f);
    }
  }
  out.trusted = cv::Mat::zeros(ref.image.size(), CV_8UC1);
  out.difference = cv::Mat(std::max(ch, 0), std::max(cw, 0), CV_32FC1,
                           cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  for (int cy = 0; cy < ch; ++cy)
    for (int cx = 0; cx < cw; ++cx) {
      const cv::Rect cell(cx * o.window, cy * o.window, o.window, o.window);
      const bool inside = cv::countNonZero(ref.mask(cell)) == cell.area();
      if (!inside) {
        // No registration can vote on a cell the mask cuts (votes need whole cells): its
        // in-mask texels follow the uncovered rule, as the margins below do.
        if (o.uncovered_trusted) out.trusted(cell).setTo(255);
        continue;
      }
      ++out.cells;
      std::vector<float>& v = votes[size_t(cy * cw + cx)];
      bool trusted = o.uncovered_trusted;
      if (v.empty()) {
        ++out.uncovered_cells;
      } else {
        std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
        const float med = v[v.size() / 2];
        out.difference.at<float>(cy, cx) = med;
        trusted = med < o.tolerance;
      }
      if (trusted) {
        ++out.trusted_cells;
        out.trusted(cell).setTo(255);
      }
    }
  // Texels in the margins beyond the last whole cell follow the uncovered rule.
  if (o.uncovered_trusted) {
    cv::Mat margin = ref.mask.clone();
    margin(cv::Rect(0, 0, cw * o.window, ch * o.window)).setTo(0);
    out.trusted.setTo(255, margin);
  }
  out.trusted.setTo(0, ref.mask == 0);
  return out;
}

}  // namespace retex::transfer
