#pragma once
// Stage 5 of the photo -> shape transfer (Wang et al. 2016, §4.3): illumination estimation.
//
// Model: in linear RGB, I(p) = R(p) * S(p) per channel, S = Σ_k c_k B_k with B_k the K
// shading basis images (geom/shading.h: one light each, directional or point) and, per channel,
// c ≥ 0, Σ_k c_k = 1. Pixel pairs (p, q) that show the same material point (from the
// registered patches: pairsFromRegistrations) must have equal reflectance I / S.
//
// Energy (Eq. 3 of the paper, in its relative form): per channel
//   E(c) = Σ_(p,q) ((I_p / S_p - I_q / S_q) / ((I_p / S_p + I_q / S_q) / 2))²
//        = Σ_(p,q) ω_pq (I_p S_q - I_q S_p)²,   ω_pq = 4 / (I_p S_q + I_q S_p)².
// Departure from the paper: Eq. 3 as printed, Σ (I_p/S_p - I_q/S_q)², is smallest when S is
// large everywhere (every reflectance shrinks towards 0); dividing by the pair's mean
// reflectance makes the residual independent of the shading's overall scale. With ω
// fixed, E is a quadratic form c^T Q c (Q = Σ ω v v^T, v_k = I_p B_k(q) - I_q B_k(p)),
// so the solve is iteratively reweighted: ω from the current S (round 0: the uniform mix
// c = 1/K), then
//   c* = argmin c^T (Q + μ I) c  subject to c ≥ 0, Σ c = 1
// by accelerated projected gradient (FISTA, step 1/λ_max, Euclidean projection onto the
// simplex; Eigen), and c moves towards c* by the longest of the steps 1, 1/2, ... 1/128 that
// lowers the true relative energy (the quadratic model alone would jump to lights that are
// dark at both pixels of many pairs, which it does not penalize); rounds stop when no step helps. μ = regularization × trace(Q) / K is a small ridge towards the uniform mix
// for directions the pairs do not constrain.
//
// With a region map (the transfer's default since issue 17), a second solver replaces the
// one above: every registered pair is a same-reflectance set of two pixels, and every
// material region is one set of sampled pixels carrying the local means (inside the region)
// of the linear photo and of every basis image (a stationary texture has the same
// local-mean reflectance everywhere on its material). Each set j has a free gain a_j:
//   E(c, a) = Σ_i (w_i (I_i - a_j(i) S_i))² / n,  w_i = 1 / I_i (pixel_relative_residual)
//             or 1 / the set's mean I,
// solved by alternating the closed-form gains with a non-negative least-squares step for c
// (FISTA on the normal equations, ridge regularization × trace / K towards 0), c rescaled
// onto the simplex each round (solveGains in illumination.cpp; docs/transfer.md §5 has the
// measurements that chose it).
//
// The photo is sRGB-encoded ([0, 1]); it is linearized (srgbToLinear) before anything is divided.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "geom/camera.h"
#include "geom/shading.h"
#include "pipelines/transfer/patches.h"
#include "pipelines/transfer/register.h"

namespace retex::transfer {

struct IlluminationOptions {
  int rounds = 8;                 // reweighting rounds (round 0 weighs by the uniform mix), >= 1
  int solver_iterations = 3000;   // projected-gradient iterations per round and channel, >= 1
  double regularization = 1e-2;   // ridge μ relative to trace(Q) / K, >= 0 (docs/transfer.md: measured choice)
  double min_intensity = 0.005;   // pairs with a linear channel value below this at either pixel are skipped, >= 0
  double min_shading = 0.01;      // a pair with S below this at a pixel costs the maximum (4); reflectance is I / max(S, min_shading), > 0
  int max_pairs = 200000;         // at most this many pairs are used (an even subsample), >= 1
  // Stationarity sets (beyond the paper, used when a region map is given): the local mean
  // of a stationary texture is the same everywhere on its material, so the pixels of one
  // material region have equal *local-mean* reflectance. Sampled pixels of each region carry
  // the local means of the photo and of every basis image (normalized Gaussian convolution
  // inside the region, so neither the background nor another material leaks in).
  double stationarity_sigma = 8;  // σ of the local mean in photo pixels (about a texture period); 0 = no stationarity sets
  int stationarity_pairs = 40000; // pixels sampled in all (split over the regions by their pixel counts), >= 0
  int region_erode = 2;           // each region is eroded by this many pixels first (the proxy's outline misses the photo's), >= 0
  double clip_level = 0.98;       // photo pixels with an sRGB channel at or above this are clipped: left out of the local means, (0, 1]
  std::uint64_t seed = 0;         // draws the stationarity samples
  bool pixel_relative_residual = true; // gain solver residuals relative to each pixel's intensity (true) or to its set's mean (false, measured: docs/transfer.md)
  std::vector<double> start;      // K coefficients (>= 0, any sum) the gain solver starts from, every channel; empty = the uniform mix
  // Point lights' inverse-square falloff (applyInverseSquareFalloff; the transfer pipeline
  // applies it to a point-light basis right after rendering it).
  std::string light_falloff = "off";  // "on": 1/r², "off": cos only (the default: the energy's choice is not yet reliable, docs/transfer.md), "auto": both, the lower energy kept
  // Silhouette alignment of the basis (alignSilhouette; the transfer pipeline applies it
  // before the estimate): S's render is moved onto the photo's object outline by an affine map.
  bool align_silhouette = true;   // false: the basis is used as rendered
  double align_blur_fraction = 0.02; // σ of the masks' blur for the ECC fit, as a fraction of the object's larger side, > 0
  double align_max_scale = 0.2;   // the map's singular values must lie within [1/(1+x), 1+x], > 0
  double align_min_gain = 0.005;  // ... and raise the IoU of S's coverage with the object mask by at least this, >= 0
  void check() const;             // throws InvalidArgument naming the field
};

// An affine map of S's render onto the photo's object outline (beyond the paper: a proxy
// rescaled by a few percent per axis shifts its shading edges off the photo's by several
// pixels, which a pixel-wise fit cannot absorb; measured in docs/transfer.md §5).
struct SilhouetteAlignment {
  cv::Matx23d warp{1, 0, 0, 0, 1, 0}; // photo pixel (x, y, 1) -> S's render pixel
  double iou_before = 0;              // IoU of S's coverage with the object mask as rendered
  double iou_after = 0;               // ... and after the warp (= iou_before when not applied)
  bool applied = false;               // the warp passed the checks (scale, gain) and is used
};

// ECC (cv::findTransformECC, MOTION_AFFINE) between the blurred object mask and S's blurred
// coverage, both CV_8UC1 of the photo's size; identity (applied = false) when the fit fails,
// distorts more than align_max_scale or gains less than align_min_gain of IoU.
SilhouetteAlignment alignSilhouette(const cv::Mat& coverage, const cv::Mat& mask, const IlluminationOptions& options);

// `img` resampled on the photo grid through alignment.warp (bilinear, or nearest with
// `nearest`; `fill` outside). Identity when the alignment is not applied.
cv::Mat alignImage(const cv::Mat& img, const SilhouetteAlignment& alignment, bool nearest, double fill = 0);

// Inverse-square falloff of point lights (beyond the paper, whose lights are far): every
// basis image k is multiplied by (reference / |position_k - P|)², P the surface point under
// the pixel (unprojected from `depth`, camera z), at covered pixels (`coverage` non-zero).
// A real point light's irradiance falls off so; a basis of cos-only point lights cannot
// represent the brightness gradient of a large flat face lit from a few units away
// (docs/transfer.md §5). `positions` are the basis's light positions (mesh coordinates,
// ShadingBasis::directions of a point-light basis), `reference` > 0 (the lights' distance
// from S's centre keeps the images' scale).
void applyInverseSquareFalloff(std::vector<cv::Mat>& images, const std::vector<cv::Vec3f>& positions,
                               const cv::Mat& depth, const cv::Mat& coverage, const geom::Camera& camera,
                               double reference);

// Two photo pixels (column x, row y) believed to show the same reflectance.
struct PixelPair {
  cv::Point a, b;
};

struct IlluminationEstimate {
  std::array<std::vector<double>, 3> coefficients;  // c_k per channel (R, G, B), each on the simplex
  cv::Mat shading;          // CV_32FC3 linear S on the photo grid; NaN where the basis does not cover
  cv::Mat reflectance;      // CV_32FC3 linear I / S (0 where not covered)
  double energy_uniform = 0;  // E (summed over channels, per pair) of the uniform mix c = 1/K
  double energy = 0;          // E of the estimate, same normalization
  int pairs_used = 0;
  int stationarity_pairs = 0; // of pairs_used, the stationarity samples (pixels of the region sets)
  double energy_start = 0;    // E at the gain solver's start (options.start, else the uniform mix), summed over channels
};

// `photo` CV_32FC3 sRGB in [0, 1]; `basis` K ≥ 1 CV_32FC1 linear shading images of the
// photo's size; `coverage` CV_8UC1 (non-zero where S is defined); pairs inside the photo.
// `regions` (optional) CV_32SC1 of the photo's size: a material label per pixel (-1 none);
// when given and options.stationarity_sigma > 0, the regions' stationarity sets join `pairs`
// and the gain solver runs (header comment).
// InvalidInput for size/type mismatches or when no usable pair remains.
IlluminationEstimate estimateIllumination(const cv::Mat& photo, const std::vector<cv::Mat>& basis,
                                          const cv::Mat& coverage, const std::vector<PixelPair>& pairs,
                                          const IlluminationOptions& options = {}, const cv::Mat& regions = {});

// The fitted lights: {"basis_size": K, "lights": [{"index": k, "direction": [x,y,z],
// "rgb": [c_R, c_G, c_B]}, ...]} for every k with a channel coefficient above
// min_coefficient, strongest (by c_R + c_G + c_B) first. `directions` has K entries.
nlohmann::json lightsToJson(const IlluminationEstimate& estimate, const std::vector<cv::Vec3f>& directions,
                            double min_coefficient = 1e-3);

// Photo pixel pairs from the successful registrations: every `stride`-th texel of patch b
// (in its mask) with its image under the registration's transform inside patch a's mask,
// each texel taken back to its photo pixel through the patches' source maps.
std::vector<PixelPair> pairsFromRegistrations(const std::vector<Patch>& patches, const RegistrationGraph& graph,
                                              int stride = 2);

// sRGB transfer function (IEC 61966-2-1), element-wise on any float image, and its inverse.
cv::Mat srgbToLinear(const cv::Mat& srgb);
cv::Mat linearToSrgb(const cv::Mat& linear);

// The shading basis a transfer rendered, recorded in illumination.json as "basis" so that a
// later stage (`retex insert`, insert.h) renders the same basis: the basis options, the
// normals it kept, the up direction and S's light rig (where the point lights were placed).
struct BasisSettings {
  geom::ShadingOptions shading;   // lights, light_distance (world units; 0 = directional), shadows, shadow-map size, AO, AO directions, biases
  std::string normals = "flat";   // the normals of the basis the illumination kept: "flat", "crease" or "vertex"
  double crease_angle_deg = 0;    // flattenCorners' crease for those normals (geom::kVertexNormals for "vertex")
  bool light_falloff = false;     // the point lights' images fall off as 1/r² (applyInverseSquareFalloff; absent in older records: false)
  cv::Vec3d up{0, 0, 1};          // the transfer's up direction (unit)
  geom::detail::LightRig rig;     // S's bounding-box centre and half diagonal
};
nlohmann::json basisSettingsJson(const BasisSettings& settings);
// Reads illumination["basis"]. InvalidInput naming `subject` when the block is missing (an
// output of a transfer older than the record) or malformed.
BasisSettings basisSettingsFromJson(const nlohmann::json& illumination, const std::string& subject);

// Euclidean projection of v onto the probability simplex {x ≥ 0, Σ x = 1}.
std::vector<double> projectToSimplex(const std::vector<double>& v);

}  // namespace retex::transfer
