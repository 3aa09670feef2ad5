#pragma once
// The colorization on the ground-truth scenes (issue 23, item 8a): one scene colorized
// (estimated camera unless told otherwise) beside the naive baseline, judged per part by
// colorize::evaluateAgainstTruth, plus the part-label accuracy of the projection in the
// estimated view. The segmentation mode is a parameter (parts today; the sdf mode joins the
// same harness).
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "geom/raster.h"
#include "geom/sdf_segment.h"
#include "pipelines/colorize/evaluate.h"
#include "pipelines/colorize/pipeline.h"
#include "support/cl_support.h"
#include "support/gt_scenes.h"

namespace retex::test {

struct GtPartRow {
  std::string part, material;
  colorize::PartFigures ours, naive;
};

struct GtSceneRow {
  std::string scene;
  bool holdout = false;
  std::string segment;
  double rotation_error_deg = 0;          // estimated camera against the true one
  double label_accuracy = 0, naive_label_accuracy = 0;
  double seconds = 0;
  std::vector<GtPartRow> parts;
  nlohmann::json summary;
};

inline const char* segmentName(colorize::Segmentation s) {
  switch (s) {
    case colorize::Segmentation::parts: return "parts";
    case colorize::Segmentation::sdf: return "sdf";
    case colorize::Segmentation::automatic: return "auto";
  }
  return "?";
}

// The true material of every photo pixel (-1 background): the true mesh rasterized by the
// true camera, its parts mapped to material keys (indices into `materials`).
inline cv::Mat trueMaterialMap(const GtScene& s, std::vector<std::string>& materials) {
  const geom::RasterMaps maps = geom::rasterize(testContext(), s.truth_mesh, s.camera, {.attributes = false});
  std::vector<int> of_part;
  for (const std::string& n : s.truth_mesh.part_names) {
    const auto it = s.material_of.find(n);
    const std::string key = it == s.material_of.end() ? "plain:" + n : it->second;
    auto m = std::find(materials.begin(), materials.end(), key);
    if (m == materials.end()) materials.push_back(key), m = materials.end() - 1;
    of_part.push_back(int(m - materials.begin()));
  }
  cv::Mat out(maps.part.size(), CV_32SC1, cv::Scalar(-1));
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const int p = maps.part.at<int>(y, x);
      if (p >= 0 && s.mask.at<uchar>(y, x)) out.at<int>(y, x) = of_part[size_t(p)];
    }
  return out;
}

inline int materialIndex(std::vector<std::string>& materials, const std::string& key) {
  auto m = std::find(materials.begin(), materials.end(), key);
  if (m == materials.end()) materials.push_back(key), m = materials.end() - 1;
  return int(m - materials.begin());
}

// Colorizes `s` with `o` (its segmentation mode set to `segment`), the camera estimated unless
// `known_camera`, and measures it and the naive baseline.
inline GtSceneRow colorizeGtScene(const GtScene& s, colorize::ColorizeOptions o, colorize::Segmentation segment,
                                  bool known_camera = false, const colorize::GtFigureOptions& go = {}) {
  GtSceneRow row;
  row.scene = s.name;
  row.holdout = s.holdout;
  row.segment = segmentName(segment);
  o.segment = segment;
  const auto t0 = std::chrono::steady_clock::now();
  const colorize::ColorizeResult r =
      colorize::colorizeShape(testContext(), s.photo, s.mask, s.proxy, known_camera ? &s.camera : nullptr, o);
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  row.summary = r.summary;
  row.rotation_error_deg = vision::rotationErrorDegrees(r.camera, s.camera);
  cv::Mat rgb;
  cv::cvtColor(s.photo, rgb, cv::COLOR_RGBA2RGB);
  const colorize::Projection naive = colorize::naiveProjection(testContext(), s.proxy, rgb, r.camera, o.up, o.projection);
  // Truths per proxy part.
  std::vector<colorize::PartTruth> truths(size_t(s.proxy.partCount()));
  for (int k = 0; k < s.proxy.partCount(); ++k) {
    const auto t = s.truths.find(s.proxy_to_true.at(s.proxy.part_names[size_t(k)]));
    if (t != s.truths.end()) truths[size_t(k)] = {t->second.first, t->second.second};
  }
  // The figures are per proxy part: with SDF segments the textured mesh's faces (the proxy's,
  // in its order) get their proxy part back for the evaluation.
  colorize::Projection judged = r.projection;
  if (r.segments.used != colorize::Segmentation::parts) {
    REQUIRE(judged.uv_mesh.faceCount() == s.proxy.faceCount());
    std::vector<int> part_of;
    for (auto f : s.proxy.tri.faces()) part_of.push_back(s.proxy.partOf(f));
    judged.uv_mesh = geom::meshWithSegments(judged.uv_mesh, part_of, s.proxy.partCount());
    judged.uv_mesh.part_names = s.proxy.part_names;
  }
  colorize::GtFigureOptions go_ours = go, go_naive = go;
  if (const char* d = std::getenv("RETEX_GT_DUMP")) {  // inspection: the evaluation renders with their squares
    go_ours.dump_prefix = std::string(d) + "/" + s.name + "_ours";
    go_naive.dump_prefix = std::string(d) + "/" + s.name + "_naive";
  }
  const std::vector<colorize::PartFigures> ours = colorize::evaluateAgainstTruth(testContext(), judged, truths, r.camera, o.up, go_ours);
  const std::vector<colorize::PartFigures> base = colorize::evaluateAgainstTruth(testContext(), naive, truths, r.camera, o.up, go_naive);
  for (int k = 0; k < s.proxy.partCount(); ++k) {
    if (truths[size_t(k)].texture.empty()) continue;
    const std::string& n = s.proxy.part_names[size_t(k)];
    row.parts.push_back({n, s.material_of.at(s.proxy_to_true.at(n)), ours[size_t(k)], base[size_t(k)]});
  }
  // Part-label accuracy in the estimated view: each rendered proxy pixel's true material (its
  // segment's) against the material the colorization gave it (the majority true material of
  // the image region its segment was matched to), and against the material of the photo
  // pixel under it (the naive projection).
  std::vector<std::string> materials;
  const cv::Mat truth = trueMaterialMap(s, materials);
  const int K = r.regions.count;
  std::vector<std::map<int, long>> region_votes(size_t(std::max(K, 1)));
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x) {
      const int l = r.regions.labels.at<int>(y, x), m = truth.at<int>(y, x);
      if (l >= 0 && l < K && m >= 0) ++region_votes[size_t(l)][m];
    }
  std::vector<int> region_material(size_t(std::max(K, 1)), -1);
  for (int l = 0; l < K; ++l) {
    long best = 0;
    for (const auto& [m, c] : region_votes[size_t(l)])
      if (c > best) best = c, region_material[size_t(l)] = m;
  }
  // The true material of each rendered pixel: its proxy part's (the proxy rendered by the
  // same camera; with parts segmentation the segment is that part).
  std::vector<int> part_material;
  for (const std::string& n : s.proxy.part_names) part_material.push_back(materialIndex(materials, s.material_of.at(s.proxy_to_true.at(n))));
  const cv::Mat proxy_part = geom::rasterize(testContext(), s.proxy, r.camera, {.attributes = false}).part;
  long n = 0, ok = 0, naive_ok = 0;
  for (int y = 0; y < r.segment_map.rows; ++y)
    for (int x = 0; x < r.segment_map.cols; ++x) {
      const int seg = r.segment_map.at<int>(y, x), pp = proxy_part.at<int>(y, x);
      if (seg < 0 || pp < 0) continue;
      ++n;
      const int want = part_material[size_t(pp)];
      const int reg = r.correspondence.segment_region[size_t(seg)];
      ok += reg >= 0 && reg < K && region_material[size_t(reg)] == want;
      naive_ok += truth.at<int>(y, x) == want;
    }
  row.label_accuracy = n ? double(ok) / n : 0;
  row.naive_label_accuracy = n ? double(naive_ok) / n : 0;
  return row;
}

inline std::string formatRow(const GtSceneRow& r) {
  std::ostringstream os;
  os << fmt::format("{}{} [{}]: camera error {:.1f}°, part-label accuracy {:.2f} (naive {:.2f}), {:.0f} s", r.scene,
                    r.holdout ? " (holdout)" : "", r.segment, r.rotation_error_deg, r.label_accuracy, r.naive_label_accuracy,
                    r.seconds);
  for (const GtPartRow& p : r.parts)
    os << fmt::format("\n   {} ({}): BDS {:.3f} / naive {:.3f} ({} / {} squares); scale {:.2f} / {:.2f}; orient err {:.0f}° / "
                      "{:.0f}°; dE00 {:.1f} / {:.1f}",
                      p.part, p.material, p.ours.bds, p.naive.bds, p.ours.squares, p.naive.squares, p.ours.scale_ratio,
                      p.naive.scale_ratio, p.ours.orientation_error_deg, p.naive.orientation_error_deg, p.ours.de00, p.naive.de00);
  return os.str();
}

}  // namespace retex::test
