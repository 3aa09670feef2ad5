#pragma once
// Texture recovery figures against a known true texture (issue 7, item 11; moved here from
// lib/pipelines/transfer/evaluate.h by issue 23 so the colorization's figures share them): how close a
// recovered texture is to the truth in appearance (bidirectional patch distance), in scale
// and in orientation, and the naive baseline the figures are compared with.
//
// Frames. A recovered texture is an image meant to be pasted onto the surface with a
// *claimed* texel density (texels per unit) and a *claimed* rotation α: its top lies α
// degrees counter-clockwise (seen from outside) from the surface's up, as
// geom::UvChartOptions::part_rotation_deg and groups.json's texture_rotation_degrees say.
// The truth is the true texture resampled to the claimed density with its own up at the
// image top (truthAtDensity, boxProjectedTruth). If the claims were exact, the recovered image would
// look like the truth rotated by -α at scale 1.
//
// Scale and orientation are measured without positional correspondence (the recovered
// texture is synthesized, not a copy): the normalized autocorrelation of the recovered
// luminance (unbiased, from a zero-padded DFT) is compared with the autocorrelation of the
// truth (circular: the truth tiles) transformed by a similarity (scale f, rotation φ), by
// Pearson correlation over the lags 2 <= |τ| <= R (on a grid of step max(1, R / 32) texels, so
// the cost does not grow with R); (f, φ) is the best over a log grid of f and a 2° grid of φ,
// refined by a finer local grid. The autocorrelation is taken on a centre crop of
// RecoveryOptions::acf_crop (default: the BDS crop): with R = crop / 3 = 32 a period of 34
// texels (lack_diamond's octagons) lies outside the compared lags and the search returns a
// meaningless optimum (period ratio 1.83 for a texture whose period is right within 3%). An autocorrelation is point-symmetric, so φ
// is known modulo 180° (modulo 90° for truths with that symmetry, truthSymmetryDeg); the
// figures use the smallest equivalent angle.
//   scale ratio      f: the recovered features are f times the size of the truth's at the
//                    claimed density (scale error |f - 1|);
//   orientation      α + φ (the truth's up in the recovered frame, carried to the surface):
//                    0 when the texture's up lands on the surface's up (orientation error
//                    |α + φ| wrapped to [0, 90]).
//   BDS              bidirectional similarity (synth/metrics.h, 7×7 Lab patches) between the
//                    recovered crop and the truth at the claimed rotation and scale, each
//                    channel of the recovered crop gain-matched to the truth's mean first
//                    (a photo gives the reflectance only up to a gain per channel).
#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/raster.h"
#include "synth/metrics.h"

namespace retex::vision {

struct RecoveryOptions {
  int crop = 96;               // side of the centre crop of the recovered texture that is measured (>= 24)
  double scale_min = 0.5;      // smallest scale ratio searched (> 0)
  double scale_max = 2.0;      // largest scale ratio searched (> scale_min)
  int lag_radius = 0;          // R, the largest autocorrelation lag compared; 0 = (the autocorrelation's crop) / 3
  int acf_crop = 0;            // side of the centre crop whose autocorrelation gives scale and orientation (>= 0; 0 = crop; clamped to the image): R must reach past the period, which a 96² crop's 32 does not for large tiles
  BdsOptions bds;              // options of the BDS figure
  void check() const;          // throws InvalidArgument naming the field
};

struct RecoveryFigures {
  double bds = 0, coherence = 0, completeness = 0;  // at the claimed scale and rotation
  double scale_ratio = 1;          // f
  double scale_error = 0;          // |f - 1|
  double orientation_deg = 0;      // α + φ wrapped to (-symmetry/2, symmetry/2]
  double orientation_error_deg = 0;// |orientation_deg|
  double symmetry_deg = 180;       // the truth's rotational symmetry: 90 when it matches itself turned by 90° (truthSymmetryDeg), else 180
  double match = 0;                // Pearson correlation of the autocorrelations at (f, φ)
  int crop = 0;                    // side of the crop measured
  int crops = 1;                   // crops the figures are medians over (measureRecoveryOverCrops)
  double bds_min = 0, bds_max = 0; // the range of the BDS over those crops
};

// The truth in a surface frame: the native true texture (CV_32FC3 sRGB, tileable) and the
// 2×2 map J from a frame texel offset (x right, y down, at the claimed density, the
// surface's up at the image top) to native texel offsets (column, row).
struct TruthFrame {
  cv::Mat texture;
  cv::Matx22d J = cv::Matx22d::eye();
};

// The truth on a surface where the texture lies undistorted at `true_texels_per_unit`:
// J = (true_texels_per_unit / density) I. InvalidInput for an empty texture or densities <= 0.
TruthFrame truthAtDensity(const cv::Mat& texture, double true_texels_per_unit, double density);

// The truth on a face of unit `normal` under Blender's box projection in object space
// (the ground-truth scenes' mapping, Cycles' svm_node_tex_image_box): the texture lies in
// the plane across the normal's dominant axis, unmirrored seen from outside, with
// (u, v) = (±y, z) on ±x faces, (∓x, z) on ±y faces and (∓y, x) on ±z faces (so on a table
// top v runs along x; before 2026-12-25 this took (x, y) there, 90° off), and on a face
// tilted by θ from that plane it is stretched by 1/cos θ along the tilt. The frame's up is
// `up` projected into the face (on a horizontal face pass the direction the UV charts map
// to +v there, their forward), its right up × normal (seen from outside, unmirrored).
TruthFrame boxProjectedTruth(const cv::Mat& texture, double true_texels_per_unit, double density, const cv::Vec3d& normal,
                             const cv::Vec3d& up);

// `img` (RGB) with each channel scaled so its mean matches `ref`'s (I = R·S is invariant
// under R·a, S/a: a photo gives the reflectance up to a gain per channel).
cv::Mat gainMatched(const cv::Mat& img, const cv::Mat& ref);

// An n×n image of the truth in its frame, rotated counter-clockwise on screen by
// `rotation_deg` and magnified by `scale` about the image centre (wrapping; the native
// texture low-passed to the frame's resolution first).
cv::Mat truthImage(const TruthFrame& truth, double rotation_deg, double scale, int n);

// `recovered`: CV_32FC3 sRGB, at least options.crop (or its own smaller side, >= 24) on both
// sides; its centre crop is measured. `truth`: the truth in the frame of the claims.
// `claimed_rotation_deg`: α. InvalidInput when an image is too small or empty.
RecoveryFigures measureRecovery(cl::Context& ctx, const cv::Mat& recovered, const TruthFrame& truth,
                                double claimed_rotation_deg, const RecoveryOptions& options = {});

// A synthesized texture measured over its extent: measureRecovery on grid x grid crops of
// options.crop (or its smaller side) centred at (i / (grid + 1)) of the width and height,
// i = 1..grid; each figure is the median over the crops (bds, coherence, completeness,
// scale ratio, orientation error; orientation_deg and match those of the crop with the
// median orientation error), bds_min / bds_max their BDS range. A texture no larger than
// one crop (a photo square) gives measureRecovery's single figure. One centre crop of a
// quilt is one sample of it: over the 3 x 3 crops of a 512² base texture the BDS spans up
// to 1 and the orientation flips by 90° in some crops (docs/transfer.md).
RecoveryFigures measureRecoveryOverCrops(cl::Context& ctx, const cv::Mat& recovered, const TruthFrame& truth,
                                         double claimed_rotation_deg, const RecoveryOptions& options = {}, int grid = 3);

// The scale ratio f and rotation φ (degrees, (-90, 90]) of `image` (CV_32FC3) relative to
// the tileable `truth`, by the autocorrelation search above; `match` receives the Pearson
// correlation at the optimum. Exposed for the tests.
cv::Vec2d autocorrelationSimilarity(const cv::Mat& image, const TruthFrame& truth, int lag_radius, double scale_min,
                                    double scale_max, double* match = nullptr);

// 90 when the tileable truth's autocorrelation turned by 90° correlates with itself by at
// least 0.85 over the lags 2 <= |τ| <= R (a square weave, a checkerboard: orientation is
// then known modulo 90°), else 180.
double truthSymmetryDeg(const TruthFrame& truth, int lag_radius);

// The naive baseline (the paper's comparison: direct projection of the photo onto S,
// without illumination correction): the texture a material gets is the photo's own pixels
// over it. Here: the largest axis-aligned square of object pixels (alpha or mask) on which
// S's raster shows one of `parts` on a face within `max_tilt_deg` of vertical (|n·up| <=
// sin max_tilt_deg, so the photo's up is the texture's up), taken from the photo as the
// texture, at the photo's own density and rotation 0, with the mean face normal under it.
// Empty when no square of at least `min_side` pixels exists.
struct NaiveTexture {
  cv::Mat image;        // CV_32FC3 sRGB
  cv::Vec3d normal;     // mean unit face normal of S under the square
  cv::Rect square;      // where it lies in the photo
};
NaiveTexture naiveBaseTexture(const cv::Mat& photo_rgb, const cv::Mat& object_mask, const geom::RasterMaps& maps,
                              const std::vector<int>& parts, const cv::Vec3d& up, double max_tilt_deg = 30,
                              int min_side = 24);

// CIEDE2000 colour difference (Sharma, Wu & Dalal 2005, with their test data's conventions)
// between two CIELab colours (L in [0, 100]).
double ciede2000(const cv::Vec3d& lab1, const cv::Vec3d& lab2);

// CIELab (D65, L in [0, 100]) of a linear-RGB colour (sRGB primaries; clamped to [0, 1]).
cv::Vec3d labOfLinearRgb(const cv::Vec3d& linear_rgb);

}  // namespace retex::vision
