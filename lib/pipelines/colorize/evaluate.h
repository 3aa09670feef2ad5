#pragma once
// Ground-truth figures of a colorization (issue 23, item 8a). The scenes (tests/data and
// ../shared/data transfer_scenes) were rendered in Blender from a known mesh whose parts
// carry known tileable textures under an object-space box projection at a known density
// (texels per unit). The colorized mesh (or the naive baseline: the photo projected from its
// camera, every unseen texel the nearest seen colour) is judged per part:
//   - texture: the textured mesh is rendered flat (no lighting) from `azimuths` cameras, the
//     photo's camera turned about up through the mesh's bounding-sphere centre (same
//     intrinsics and distance: the photo's scale); in each render the largest axis-aligned
//     square of the part on faces within max_tilt_deg of vertical, and the largest on faces
//     within max_tilt_deg of horizontal, are measured by vision::measureRecovery against the truth as that render shows it
//     (truthInView: the box-projected texture carried through the camera's perspective at
//     the square's centre, so foreshortening is in the truth frame, not an error): BDS
//     (gain-matched per channel), scale ratio f and orientation error; each figure is the
//     median over the renders that have a square.
//   - colour: the part's mean texel colour (linear RGB) against the true texture's mean after
//     one global gain shared by all measured parts (Σ truth / Σ recovered over the channels:
//     the illumination scale is ambiguous), CIEDE2000.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "geom/camera.h"
#include "io/mesh.h"
#include "pipelines/colorize/project.h"
#include "vision/texture_recovery.h"

namespace retex::colorize {

// One part's truth: its texture (CV_32FC3 sRGB, tileable) at `texels_per_unit` under the
// box projection; an empty texture = not measured (an untextured part).
struct PartTruth {
  cv::Mat texture;
  double texels_per_unit = 0;
};

struct GtFigureOptions {
  vision::RecoveryOptions recovery;  // BDS / scale / orientation; the crop shrinks to a smaller square's side
  int azimuths = 4;                  // evaluation renders: the photo's camera turned by k·360°/azimuths about up (1..36)
  double max_tilt_deg = 30;          // squares only on faces within this angle of vertical, or of horizontal (1..89)
  int min_side = 24;                 // smallest square measured (>= 24, the recovery's least crop)
  std::string dump_prefix;           // non-empty: every render written to <prefix>_r<k>.png with its squares outlined and their BDS
                                     // in the file <prefix>_r<k>.txt (inspection)
  void check() const;                // throws InvalidArgument naming the field
};

struct PartFigures {
  int squares = 0;                   // squares measured over the renders (the texture figures are their medians)
  double bds = 0;                    // BDS of the recovered texture against the truth
  double scale_ratio = 1;            // f (1 = the truth's scale)
  double orientation_error_deg = 0;  // |orientation| modulo the truth's symmetry
  double de00 = -1;                  // mean-colour CIEDE2000 after the global gain (-1: the part has no truth)
  cv::Vec3d mean_linear{0, 0, 0};    // the part's mean texel colour, linear RGB (before the gain)
};

// The photo's camera turned about `up` through the mesh's bounding-sphere centre by
// k · 360° / count, k = 0..count-1 (k = 0: the camera itself).
std::vector<geom::Camera> turnedCameras(const io::Mesh& mesh, const geom::Camera& camera, const cv::Vec3d& up, int count);

// The truth as `camera` shows it around pixel `at` on a plane of unit `normal` through the
// point at camera depth `depth` there: J maps an image offset (x right, y down, pixels) to
// native texel offsets of the box projection (see vision::boxProjectedTruth; `up` its frame's
// up, not parallel to the normal: on horizontal faces the axis the box projection's v follows).
vision::TruthFrame truthInView(const cv::Mat& texture, double texels_per_unit, const geom::Camera& camera,
                               const cv::Point2d& at, double depth, const cv::Vec3d& normal, const cv::Vec3d& up);

// Per part of p.uv_mesh: its mean texel colour, linear RGB (zero for a part without texels).
std::vector<cv::Vec3d> partMeanColours(const Projection& p);

// The true texture's mean colour, linear RGB.
cv::Vec3d textureMeanLinear(const cv::Mat& srgb);

// CIEDE2000 per entry of `recovered` against `truth` after one global gain g = Σ truth / Σ
// recovered over the entries whose `measured` is set (and all three channels); -1 elsewhere.
std::vector<double> gainMatchedDe00(const std::vector<cv::Vec3d>& recovered, const std::vector<cv::Vec3d>& truth,
                                    const std::vector<char>& measured);

// The figures per part of p.uv_mesh (truths indexed by part id; size = partCount()). The
// renders use `camera` (the photo's, estimated or known). InvalidInput for size mismatches.
std::vector<PartFigures> evaluateAgainstTruth(cl::Context& ctx, const Projection& p, const std::vector<PartTruth>& truths,
                                              const geom::Camera& camera, const cv::Vec3d& up,
                                              const GtFigureOptions& options = {});

}  // namespace retex::colorize
