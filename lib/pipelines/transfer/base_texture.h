#pragma once
// Stage 6, second half, of the photo -> shape transfer (Wang et al. 2016, §4.4): the base
// texture of one material group.
//
//  1. Reference: the group's patch sampled from the most photo pixels (its square's area;
//     ties by rectified mask area) — the reference of trustableRegions, which registers
//     every other patch of the group onto it. "Largest" is taken in the photo: on the
//     ground-truth PELLO scene the largest rectified patch was the seat seen at a grazing
//     angle (31² photo pixels stretched to 33×77 texels, blurred), the largest in the photo
//     the backrest (43²).
//  2. Reflectance of the reference: the estimated linear shading S (stage 5, photo grid) is
//     resampled onto the rectified texels through the patch's source map; the photo texels
//     are linearized (undo sRGB), divided by S / mean(S over the patch) (so the shading's
//     variation is removed and the patch keeps its mean brightness: I = R·S is invariant
//     under R·a, S/a, and this picks the a that keeps the photo's exposure), clamped to
//     [0, 1] and encoded back to sRGB.
//  3. Holes: texels outside the patch's mask, untrusted 20x20 cells and texels where S is
//     undefined (NaN) or below min_shading are filled by `inpaint` (synth/inpaint.h) from the
//     trusted texels. When the completion engine refuses (no known patch left), the hole is
//     filled with the mean colour of the known texels and a warning is logged.
//  2b. Validation of the shading (validate_shading): I = R·S with a stationary R, so a right
//     S flattens the exemplar's slow variation (its local mean at a sixth of its side); when
//     the divided exemplar varies more slowly-and-strongly than the photo's own texels
//     (slowVariation), the estimate is contradicted on this material and the photo's texels
//     are kept (warning; `shading_divided` false in groups.json).
//  3b. A reference whose shorter side is below exemplar.min_side texels is replaced, as the
//     exemplar's source, by its extension through S's flattened surface (exemplar.h) when
//     a SurfaceView is given: same axes and density, several texture periods instead of
//     one or two. Its reflectance, trust (the group's patches registered onto it) and holes
//     follow steps 2 and 3; the orientation still comes from the reference's registrations.
//  3c. The exemplar (reference or extension) is checked to be texture (stationarity.h):
//     texels near S's discontinuities or with an outlying local mean are cropped away or
//     become holes.
//  4. The filled exemplar is quilted (synth/quilt.h, Efros & Freeman; not a tiling) into a
//     size x size texture.
// A group without patches (plain) gets a size x size image of its plain colour.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "pipelines/transfer/exemplar.h"
#include "pipelines/transfer/grouping.h"
#include "pipelines/transfer/patches.h"
#include "pipelines/transfer/register.h"
#include "pipelines/transfer/stationarity.h"
#include "pipelines/transfer/trust.h"
#include "synth/inpaint.h"
#include "synth/quilt.h"

namespace retex::transfer {

struct BaseTextureOptions {
  int size = 2048;             // side of the base texture (16..16384)
  double min_shading = 0.02;   // texels whose (mean-normalized) shading is below this are holes (> 0)
  bool correct_illumination = true; // false: the naive baseline (the photo's texels as they are, no division by S)
  bool validate_shading = true;     // keep the division by S only when it does not make the exemplar's slow variation (slowVariation, sigma = shorter side / 6) exceed the photo's
  TrustOptions trust;          // trustable regions of the reference
  ExemplarOptions exemplar;    // a small reference extended through S's own flattening (exemplar.h); needs a SurfaceView
  StationarityOptions stationarity; // the exemplar checked to be texture, cropped or holed where not (stationarity.h); needs a SurfaceView
  InpaintOptions inpaint;      // hole filling
  QuiltOptions quilt;          // synthesis (its seed is replaced by the caller's seed)
  void check() const;          // throws InvalidArgument naming the field
};

struct BaseTexture {
  bool plain = false;            // plain-colour group (no patch)
  cv::Vec3f plain_color{0, 0, 0};
  int reference_patch = -1;      // index into the patch list (-1 when plain)
  cv::Mat reflectance;           // CV_32FC3 sRGB reflectance of the reference (before filling)
  cv::Mat hole;                  // CV_8UC1 texels that were filled (255)
  cv::Mat exemplar;              // CV_32FC3 the filled reflectance (quilting's exemplar)
  cv::Mat texture;               // CV_32FC3 sRGB base texture, size x size
  TrustResult trust;             // trustable regions of the reference
  double hole_fraction = 0;      // filled texels / exemplar texels
  bool inpaint_fallback = false; // the hole was filled with the mean colour
  double tiling_share = 0;       // QuiltResult::tilingShare of the synthesis (1 = a plain tiling)
  bool shading_divided = true;   // the exemplar is the photo divided by the estimated shading (false: the photo's texels, see validate_shading)
  double nonstationarity_corrected = 0, nonstationarity_photo = 0;  // slowVariation of the divided and of the raw exemplar (0 when not measured)
  ExtendedExemplar extension;    // the reference extended through the mesh (extension.used: it is the exemplar's source)
  TrustResult extension_trust;   // trustable regions of the extension (the group's other patches registered onto it)
  bool stationarity_checked = false;
  StationarityCheck stationarity; // what the check found and did (action "cropped": the exemplar is its crop)
  cv::Size exemplar_before_check; // the exemplar's size before the check
  cv::Mat exemplar_source;        // CV_32FC2 photo coordinates of each exemplar texel (the patch's source map)
  cv::Mat exemplar_known;         // CV_8UC1 texels taken from the photo (255); the rest were filled
};

// `patches` / `prepared` of the whole photo (same order), `group` from groupMaterials,
// `shading` the CV_32FC3 linear shading on the photo grid (NaN where undefined).
BaseTexture buildBaseTexture(cl::Context& ctx, const MaterialGroup& group, const std::vector<Patch>& patches,
                             const std::vector<PreparedPatch>& prepared, const cv::Mat& shading,
                             const BaseTextureOptions& options, std::uint64_t seed,
                             const SurfaceView& surface = {});

// Slow variation of an exemplar: the coefficient of variation (std / mean) over the `valid`
// texels of its linear luminance's local mean (Gaussian of `sigma` texels, normalized over
// the valid texels). A stationary texture has little; shading left in adds to it.
double slowVariation(const cv::Mat& srgb, const cv::Mat& valid, double sigma);

// The reflectance of one rectified patch (step 2 above); `valid` gets 255 where S was usable.
cv::Mat patchReflectance(const Patch& patch, const cv::Mat& shading, double min_shading, cv::Mat& valid);

}  // namespace retex::transfer
