#pragma once
// Ground truth for cross-sections (issue 24 item 7): true slices of procedural solid textures
// rendered by POV-Ray (Debian's `povray`, run as a child process) from the solid-texture
// includes in ../shared/data/solid/, a model textured from one planar slice of the same solid,
// its synthesized cut compared with the true slice at another position by the bidirectional
// patch distance (synth/metrics.h), beside the naive baseline: the reference image pasted at a
// random offset (and, for the oriented case, a random rotation) onto the cut.
#include <cstdint>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "pipelines/volume/section.h"

namespace retex::volume {

namespace fs = std::filesystem;

// A POV-Ray solid texture: `texture` declared in `include` (found on `library`), scaled by
// `scale`, rotated by `rotate_deg` (POV's x, y, z rotation) and moved by `translate`, evaluated
// at model coordinates.
struct PovSolid {
  std::string include;                  // e.g. "povray_woods.inc"
  std::string texture;                  // e.g. "T_Wood1"
  double scale = 1.0;                   // texture scale (> 0)
  cv::Vec3d rotate_deg{0, 0, 0};        // texture rotation after scaling
  std::string extra_includes;           // includes the solid needs first (e.g. "colors.inc")
  cv::Vec3d translate{0, 0, 0};         // texture translation after the rotation
};

// True when the `povray` executable runs.
bool povrayAvailable();

// The solid's colour (CV_32FC3 RGB, gamma as POV writes it, no lighting: ambient 1) at the
// points origin + (i + 0.5) ax + (j + 0.5) ay of pixel (i, j), i < size.width, j < size.height,
// by one orthographic POV-Ray render of that plane into `work_dir`. Error when povray fails.
cv::Mat renderPovSlice(const PovSolid& solid, const fs::path& library, const cv::Vec3d& origin, const cv::Vec3d& ax,
                       const cv::Vec3d& ay, cv::Size size, const fs::path& work_dir);

struct GroundTruthOptions {
  int reference_side = 128;    // reference slice side (pixels at the cut's pixel size), 32..512
  int crop_side = 128;         // compared square of the cut (pixels), 32..512
  double pixel_size = 1.0 / 256;  // the cut's pixel size (unit-box units), as geom::CutOptions
  int patch_size = 7;          // BDS patch side
  double oriented_slant_deg = 30;  // oriented case: the angle between the wood's axis and the cut, 10..80 degrees
  SectionOptions section;      // the cut's synthesis options (defaults: the pipeline's)
  void check() const;          // throws InvalidArgument naming the field
};

struct GroundTruthResult {
  double bds = 0;           // synthesized cut vs the true slice
  double baseline_bds = 0;  // pasted reference vs the true slice
  cv::Mat reference, synthesized, baseline, truth;  // CV_32FC3, the compared crops and the reference
  double render_ms = 0, synth_ms = 0, bds_ms = 0;   // wall time of the POV-Ray renders, the cut's synthesis, the two BDS
};

// "isotropic": POV stone in a sphere, the reference a slice at z = 0.37, the cut the plane y = -0.06.
// "layered": POV wood in a cylinder along +Y (rings about the axis), the reference the slice
// through the axis (rows: radius 0..0.45, the bound strokes its top and bottom rows), the cut
// the plane y = 0 across the axis (rings); bounds: the axis (a polyline) and the cylinder's side.
// "oriented": POV wood along +Z (constant along its axis) whose rings' centre lies 2 units off
// the model, so that the cross-section across the axis is a stationary field of nearly straight
// rings (what §4.3's top face assumes), in a sphere with flow arrows along +Z; the reference the
// slice across the axis at z = 0.37, the cut the plane through the centre at slant
// `oriented_slant_deg` to the axis (view pitch = the slant, horizontal stroke), where the true
// slice shows the rings stretched by 1 / sin(slant) along the projected axis.
// Model files are written into work_dir. InvalidArgument for another case name.
GroundTruthResult runGroundTruth(cl::Context& ctx, const std::string& which, const fs::path& solid_dir,
                                 const fs::path& work_dir, std::uint64_t seed, const GroundTruthOptions& options = {});

}  // namespace retex::volume
