#pragma once
// Pixel-based texture synthesis (the Wei & Levoy 2000 family), in two forms:
//
//  * `pixelSynth` (OpenCL) and its twin `ref::pixelSynth` (C++): the parallel scheme of
//    Lefebvre & Hoppe 2005. The output is a field of exemplar coordinates S, refined
//    coarse to fine over an exemplar Gaussian pyramid: at the coarsest level S starts as
//    hash-random exemplar pixels; every finer level upsamples S (child = 2 S(parent) +
//    child offset), jitters it, and runs correction passes. A pass visits the pixels in
//    sub_grid x sub_grid interleaved sub-passes; each pixel of a sub-pass gathers its
//    (full, square or 5x3) neighbourhood of current colours in CIELab, projects it on the
//    level's PCA basis, and takes the best of its k-coherence candidates (Tong et al.
//    2002: for each 3x3 neighbour q, the exemplar pixel S(q) shifted back by q - p, and
//    that pixel's k-1 precomputed most similar exemplar pixels) plus a few random ones.
//    Both draw their random numbers from the same stateless hash (lib/core/hash.h =
//    kernels/common/random.clh) and sum in the same order, so on the same input they
//    give the same coordinates.
//  * `ref::pixelSynthSequential`: the exact sequential Wei-Levoy algorithm (scanline order,
//    causal L-shaped neighbourhood plus the parent level's square one, brute-force search
//    over every exemplar pixel in full dimension) for small sizes: the quality reference.
//
// Control maps (layered textures, Owada et al. 2004 §4.2): with an exemplar and a target
// control map, candidates are restricted to exemplar pixels whose control value falls in
// the target pixel's bin (control_bins bins over [0, 1]), and neighbourhoods are sampled in
// a frame rotated so the control gradients agree (exemplar frame: the exemplar control
// gradient; target frame: the target control gradient). Orientation fields (oriented
// textures): the target frame is rotated by the field's angle. Frames are per pixel; the
// exemplar's rotated neighbourhoods are sampled bilinearly when its features are built.
//
//   PixelSynthOptions o;                       // 3 levels, 3x3 coarse, 5x5 fine
//   Rng rng(seed);
//   PixelSynthResult r = pixelSynth(ctx, exemplar, {300, 300}, o, rng);
//   io::writeImage("out.png", r.image);
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "core/rng.h"

namespace retex {

enum class PixelNeighborhood {
  Square,   // side x side square (parallel correction passes use full squares, as Lefebvre-Hoppe)
  LShaped,  // Wei-Levoy causal L (rows above + left half of the centre row); sequential only:
            // the parallel algorithm uses the full square of the same side instead
  Rect5x3,  // Owada's 5 (along the layers) x 3 (across) rectangle for layered textures
};
// "square" / "lshaped" / "rect5x3"; parse throws InvalidArgument naming `what`.
PixelNeighborhood parsePixelNeighborhood(const std::string& name, const std::string& what = "neighborhood shape");
const char* pixelNeighborhoodName(PixelNeighborhood shape);

struct PixelSynthOptions {
  int levels = 3;                                   // pyramid levels, 1..8 (the exemplar's coarsest level must be >= the coarse neighbourhood)
  int neighborhood = 5;                             // neighbourhood side at the finer levels, odd, 3..9
  int coarse_neighborhood = 3;                      // neighbourhood side at the coarsest level, odd, 3..9
  PixelNeighborhood shape = PixelNeighborhood::Square;  // fine-level shape (coarsest level: always square)
  int passes = 2;                                   // correction passes per finer level, 0..16
  int coarse_passes = 4;                            // correction passes at the coarsest level, 1..32
  int sub_grid = 2;                                 // sub-passes of a pass: sub_grid² interleaved grids, 1..4
  int k = 4;                                        // k-coherence set size per exemplar pixel (1 = plain coherence), 1..16
  int pca_dims = 8;                                 // PCA dimensions of neighbourhood vectors: 4, 8, 12 or 16
  int random_candidates = 1;                        // random exemplar pixels tried per pixel and pass, 0..8
  float jitter = 0.0f;                              // per-pixel jitter amplitude (exemplar pixels) after each upsampling, 0..8
  int min_separation = 3;                           // similarity-set members lie >= this far (Chebyshev) from the pixel and each other, 0..16
  float init_block = 0.7f;                          // coarsest level starts as tiles copied from random exemplar offsets, tile side = this x the
                                                    // coarsest exemplar's valid side (0 = random pixels), 0..1; ignored with control maps
  float kappa = 8.0f;                               // coherence bias: non-coherent candidates' distance x (1 + kappa), >= 0
  int control_bins = 32;                            // control-map bins over [0, 1], 1..256
  bool rotate_by_control = true;                    // with control maps: align neighbourhood frames with the control gradients
  void check() const;                               // throws InvalidArgument naming the field
};

// Optional inputs; an empty Mat means "not given".
struct PixelSynthInputs {
  cv::Mat exemplar_control;  // CV_32FC1, exemplar size, values in [0, 1] (needs target_control)
  cv::Mat target_control;    // CV_32FC1, output size, values in [0, 1] (needs exemplar_control)
  cv::Mat orientation;       // output size: CV_32FC1 angle in radians, or CV_32FC2 direction (x, y)
  // Masks (CV_8UC1, nonzero = inside; Owada et al. §4.1: a region's pixels of the cut drawn from
  // the region's part of the reference image):
  cv::Mat exemplar_mask;     // exemplar size: only exemplar pixels inside are drawn (centres; neighbourhoods
                             // may reach outside). Runs the control-bin variant (one bin when there are no
                             // control maps): per-pixel random start, >= 1 random candidate
  cv::Mat target_mask;       // output size: only pixels inside are synthesized; outside ones are not read (see
                             // kernels/synth/pixel.cl MASK) and come back as coords (-1, -1), colour 0
};

// One synthesized level (coarsest first): what a progressive viewer shows.
struct PixelLevel {
  int level = 0;          // 0 = finest
  cv::Mat coords;         // CV_32SC2: exemplar coordinates (x, y) at this level's exemplar resolution
  cv::Mat image;          // CV_32FC3 RGB: the level's exemplar colours at `coords`
  cv::Size exemplar_size; // size of the exemplar pyramid level
};
// Called once per level as soon as it is done (coarsest first).
using PixelLevelCallback = std::function<void(const PixelLevel&)>;

struct PixelSynthResult {
  cv::Mat image;   // CV_32FC3 RGB, the output size: exemplar pixels at `coords`
  cv::Mat coords;  // CV_32SC2: exemplar coordinate (x, y) of every output pixel
  int levels = 0;  // levels run
};

// Parallel synthesis on ctx's device. `exemplar`: RGB(A) (float [0,1] or 8/16-bit).
// Throws InvalidInput for an empty or too small exemplar, a bad output size, or control
// maps / orientation fields of the wrong size or type. Draws one 32-bit seed from rng.
PixelSynthResult pixelSynth(cl::Context& ctx, const cv::Mat& exemplar, cv::Size size, const PixelSynthOptions& options,
                            Rng& rng, const PixelSynthInputs& inputs = {}, const PixelLevelCallback& on_level = {});

// --- shared by the wrapper and the twin (the host-side precomputation) ---
namespace detail {

// Everything about one pyramid level that both backends read.
struct PixelLevelPlan {
  cv::Size ex_size, tgt_size;
  int margin = 0;                  // valid exemplar centres: [margin, size - 1 - margin]
  int dims = 0;                    // PCA dimensions
  std::vector<cv::Vec2f> offsets;  // neighbourhood offsets in the canonical frame
  std::vector<float> projection;   // (3 * offsets) x dims, row j = value j (offset j/3, Lab channel j%3), Gaussian weight folded in
  std::vector<float> mean;         // 3 * offsets: mean neighbourhood vector
  std::vector<cv::Vec4f> ex_lab;   // exemplar Lab per pixel (w = 0)
  std::vector<float> ex_feat;      // dims per exemplar pixel: projected (rotated) neighbourhood
  std::vector<int> sim;            // k per exemplar pixel: similarity set (linear indices; [0] = the pixel)
  std::vector<cv::Vec2f> ex_frame; // (cos, sin) of the exemplar frame per pixel (empty = all 0 angle)
  std::vector<cv::Vec2f> tgt_frame;// (cos, sin) of the target frame per target pixel (empty = all 0 angle)
  std::vector<int> ex_bin;         // control bin per exemplar pixel (empty = no control)
  std::vector<int> tgt_bin;        // control bin per target pixel, already mapped to a non-empty exemplar bin
  std::vector<int> bin_start;      // bins + 1 prefix offsets into bin_pixels
  std::vector<int> bin_pixels;     // valid exemplar pixels (linear) sorted by bin, row-major within a bin
  std::vector<int> tgt_mask;       // 1 = synthesize, per target pixel (empty = all); a coarser level's pixel is
                                   // inside when any of its children is
  cv::Mat ex_rgb;                  // CV_32FC3 the exemplar level in RGB (for output colours)
};

struct PixelPlan {
  std::vector<PixelLevelPlan> levels;  // [0] = finest
  int k = 1;
  bool frames = false;   // any rotated frame
  bool control = false;  // control bins in use (control maps, or an exemplar mask: ex_bin -1 = outside)
  bool masked = false;   // a target mask (tgt_mask) in use
  bool maps = false;           // built with an exemplar control map (a target one must be attached)
  bool exemplar_mask = false;  // built with an exemplar mask
  bool orientation = false;    // built for an orientation field (one must be attached)
  cv::Size exemplar_size;      // the full-resolution exemplar's size
  int control_bins = 1;        // bins of ex_bin (options.control_bins with control maps, else 1)
};

PixelPlan buildPixelPlan(const cv::Mat& exemplar, cv::Size size, const PixelSynthOptions& options,
                         const PixelSynthInputs& inputs);

// The plan in two halves, so the exemplar's (pyramid, Lab, PCA, features, similarity sets, bins:
// the costly part) can be reused for many outputs: buildPixelPlan = attachPixelTarget(
// buildPixelExemplarPlan(...)). The exemplar half reads inputs.exemplar_control,
// inputs.exemplar_mask and whether inputs.orientation is given (not its values); the target
// half adds the output size, target control map, orientation field and target mask, which
// must match the exemplar half (InvalidArgument "inputs" / "options" otherwise).
PixelPlan buildPixelExemplarPlan(const cv::Mat& exemplar, const PixelSynthOptions& options,
                                 const PixelSynthInputs& inputs);
PixelPlan attachPixelTarget(const PixelPlan& exemplar_plan, cv::Size size, const PixelSynthOptions& options,
                            const PixelSynthInputs& inputs);

// Random-number draw index of (level, pass, sub-pass, draw): the `c` word of hash32x4.
inline std::uint32_t pixelDraw(int level, int pass, int sub, int draw) {
  return (std::uint32_t(level) << 24) ^ (std::uint32_t(pass) << 16) ^ (std::uint32_t(sub) << 8) ^ std::uint32_t(draw);
}

// The operations of the parallel algorithm, implemented by the kernel wrapper and the twin.
class PixelBackend {
 public:
  virtual ~PixelBackend() = default;
  // Coarsest level: random coordinates (per pixel, or per block x block tile; control maps: per pixel from the bin).
  virtual void init(int level, std::uint32_t seed, int block) = 0;
  virtual void upsample(int level, std::uint32_t seed, float jitter) = 0; // from level + 1 to level
  // kappa_scale multiplies the distance of non-coherent candidates (similarity-set members, random ones).
  virtual void correct(int level, int pass, int sub, int sub_grid, std::uint32_t seed, int n_random,
                       float kappa_scale) = 0;
  virtual cv::Mat coords(int level) = 0;                                  // CV_32SC2 current coordinates
};

// One step of the level loop: level l (levels - 1 = coarsest: init, else upsample from l + 1) and its passes.
void runPixelLevel(const PixelPlan& plan, const PixelSynthOptions& options, std::uint32_t seed, PixelBackend& backend,
                   int level);
// The level's coordinates (masked) and colours, as the level callback gets them.
PixelLevel pixelLevelResult(const PixelPlan& plan, PixelBackend& backend, int level);

// The level loop shared by wrapper and twin.
PixelSynthResult runPixelSynth(const PixelPlan& plan, const PixelSynthOptions& options, std::uint32_t seed,
                               PixelBackend& backend, const PixelLevelCallback& on_level);

// RGB image of a level from its coordinates (coordinates (-1, -1): black).
cv::Mat pixelLevelImage(const PixelLevelPlan& level, const cv::Mat& coords);

}  // namespace detail

// pixelSynth on a prepared plan (detail::buildPixelPlan, or an exemplar plan reused across
// outputs through detail::attachPixelTarget), one level per step() — so a caller can
// interleave several syntheses (every region's coarse levels before any fine one). Draws the
// seed from rng at construction, as pixelSynth does after building its plan: the same plan,
// options and rng state give the same levels and result as pixelSynth.
class PixelSynthRun {
 public:
  PixelSynthRun(cl::Context& ctx, detail::PixelPlan plan, const PixelSynthOptions& options, Rng& rng);
  ~PixelSynthRun();
  PixelSynthRun(PixelSynthRun&&) noexcept;
  PixelSynthRun& operator=(PixelSynthRun&&) noexcept;
  int levels() const;      // pyramid levels of the plan
  int nextLevel() const;   // the level step() runs next (levels() - 1 = coarsest ... 0), -1 when finished
  PixelLevel step();       // runs the next level; returns it (level 0: the finished output's coords and colours)
  PixelSynthResult result() const;  // after the last step (InvalidArgument "step" before)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

namespace ref {

// The C++ twin of pixelSynth: the same algorithm and random numbers, on the host.
PixelSynthResult pixelSynth(const cv::Mat& exemplar, cv::Size size, const PixelSynthOptions& options, Rng& rng,
                            const PixelSynthInputs& inputs = {}, const PixelLevelCallback& on_level = {});

// Exact sequential Wei-Levoy synthesis (small sizes: cost = output pixels x exemplar
// pixels x neighbourhood): scanline order (or, with control maps, increasing target
// control value), causal neighbourhood of options.shape at the finer levels (L-shaped =
// Wei-Levoy; square / 5x3 use the already synthesized pixels of that window) plus the
// parent level's full square, brute-force best match over the valid exemplar pixels
// (restricted to the target pixel's control bin). Output borders are toroidal, as Wei-Levoy.
// Uses options.levels, neighborhood, coarse_neighborhood, shape and control_bins. Takes no masks
// (InvalidInput naming "exemplar_mask" / "target_mask").
PixelSynthResult pixelSynthSequential(const cv::Mat& exemplar, cv::Size size, const PixelSynthOptions& options,
                                      Rng& rng, const PixelSynthInputs& inputs = {});

}  // namespace ref

}  // namespace retex
