#pragma once
// The transfer's view of the ground-truth scenes: the scene loader is tests/support/gt_scenes.h
// (shared with the colorization's tests); here what judges one transfer group against them.
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "geom/camera.h"
#include "geom/raster.h"
#include "geom/uv_charts.h"
#include "io/image.h"
#include "io/mesh.h"
#include "pipelines/transfer/evaluate.h"
#include "support/gt_scenes.h"
#include "support/test_support.h"

namespace retex::test {

// min ||B c - s||² over c >= 0 (projected FISTA), B n x K: the oracle fits of the shading basis.
inline Eigen::VectorXd nnlsFit(const Eigen::MatrixXd& B, const Eigen::VectorXd& s, int iterations = 3000) {
  const Eigen::MatrixXd A = B.transpose() * B;
  const Eigen::VectorXd b = B.transpose() * s;
  const double L = std::max(1e-300, Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(A, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(B.cols()), y = x;
  double t = 1;
  for (int it = 0; it < iterations; ++it) {
    const Eigen::VectorXd xn = (y - (A * y - b) / L).cwiseMax(0.0);
    const double tn = (1 + std::sqrt(1 + 4 * t * t)) / 2;
    y = xn + ((t - 1) / tn) * (xn - x);
    x = xn;
    t = tn;
  }
  return x;
}


// One group's texture as the texture-recovery figures judge it (evaluate_test, scenes_test):
// `ours` the group's base texture (a flat crop of its colour for a plain group), the truth
// on the face its texture came from (the reference patch's, in the UV charts' frame of that
// face: forward on a horizontal one), the naive baseline for the proxy part `part`, the crop size
// (the naive square's side, at most 96) and the claimed rotation.
struct GroupAgainstTruth {
  cv::Mat ours;
  transfer::TruthFrame truth;
  transfer::NaiveTexture naive;
  transfer::RecoveryOptions ro;
  double alpha = 0, density = 0;
  bool horizontal = false;  // judged on a face that maps the charts' forward direction (a horizontal reference)
};

// `g` one entry of groups.json, `patches` patches.json's "patches", `out` the transfer's
// output folder, `rgb` the photo (RGB), `maps` S rasterized by the camera.
inline GroupAgainstTruth groupAgainstTruth(const nlohmann::json& g, const nlohmann::json& patches, const fs::path& out,
                                           const io::Mesh& proxy, const std::string& part, const cv::Mat& true_texture,
                                           double true_texels_per_unit, const cv::Mat& rgb, const cv::Mat& mask,
                                           const geom::RasterMaps& maps, const cv::Vec3d& up) {
  GroupAgainstTruth r;
  r.density = g["texels_per_unit"];
  std::vector<int> ids;
  for (size_t i = 0; i < proxy.part_names.size(); ++i)
    if (proxy.part_names[i] == part) ids.push_back(int(i));
  r.naive = transfer::naiveBaseTexture(rgb, mask, maps, ids, up);
  r.ro.crop = r.naive.image.empty() ? 96 : std::min(96, r.naive.image.cols);
  // Scale and orientation from 256² crops where the texture has them (a 512² base texture):
  // a 96² crop compares lags up to 32 only, shorter than lack_diamond's period (34.6 texels).
  // The naive square (at most 96²) and the ideal crop keep their own size.
  r.ro.acf_crop = 256;
  cv::Vec3d ref_normal = up;
  bool reference = false;  // the reference patch's normal is known
  if (g["plain_color"].is_null()) {
    r.ours = io::readImage(out / "textures" / g["texture"].get<std::string>(), {3, false});
    for (const auto& p : patches)
      if (p["index"] == g["reference_patch"]) {
        ref_normal = {p["normal"][0].get<double>(), p["normal"][1].get<double>(), p["normal"][2].get<double>()};
        reference = true;
      }
  } else {
    const auto& c = g["plain_color"];
    r.ours = cv::Mat(r.ro.crop, r.ro.crop, CV_32FC3, cv::Scalar(c[0].get<double>(), c[1].get<double>(), c[2].get<double>()));
  }
  // The frame of the face the texture came from, as the UV charts orient it: the surface's up
  // projected into the face, rotated by texture_rotation_degrees; on a face within the charts'
  // up_fallback_deg of ±up (a seat, a table top) their forward direction, rotated by
  // texture_rotation_forward_degrees (geom::UvChartOptions, transfer/orientation.h). A plain
  // group (no reference) is judged on a vertical face: the naive square's, else -y.
  geom::UvChartOptions charts;
  charts.up = up;
  const cv::Vec3d u = up / cv::norm(up);
  if (reference && std::abs(ref_normal.dot(u)) > std::cos(charts.up_fallback_deg * CV_PI / 180)) {
    r.truth = transfer::boxProjectedTruth(true_texture, true_texels_per_unit, r.density, ref_normal, charts.forwardDirection());
    r.alpha = g.value("texture_rotation_forward_degrees", 0.0);
    r.horizontal = true;
  } else {
    const cv::Vec3d tn = reference ? ref_normal : (r.naive.image.empty() ? cv::Vec3d(0, -1, 0) : r.naive.normal);
    r.truth = transfer::boxProjectedTruth(true_texture, true_texels_per_unit, r.density, tn, up);
    r.alpha = g["texture_rotation_degrees"];
  }
  return r;
}

}  // namespace retex::test
