#pragma once
// Voting: the M-step of texture optimization (Kwatra et al. 2005) and of completion
// (Wexler et al. 2007). Every target pixel becomes the weighted average of the source
// pixels the overlapping patches of a nearest-neighbour field put on it: the patch
// centred at target pixel q (matched to source centre m(q)) puts source pixel
// m(q) + d on target pixel q + d, for every d in the patch. Robust weight per patch:
//   w(q) = (1 + dist(q) / (patch_size² · sigma2)) ^ (-weight_power)
// dist(q) being the NNF's patch SSD (Lab + guides), so sigma2 is a per-pixel squared
// distance scale. Kwatra's robust norm |z - x|^(r-2) with r = 0.8 is weight_power 0.6;
// weight_power 0 is the plain average. patch_size 1 copies each pixel's own match.
//
//   cl::DeviceImage img = vote(source, nnf, VoteOptions{});             // target size, source channels
//   cl::DeviceImage hole = vote(source, nnf, o, &current, &mask_buffer); // only where mask != 0
//
// retex::ref::vote is the C++ twin (same loop order; float sums, pow may differ in the
// last bits: tests allow 1e-5).
#include "cl/buffer.h"
#include "cl/device_image.h"
#include "synth/patchmatch.h"

namespace retex {

struct VoteOptions {
  int patch_size = 7;         // side of the voting patches, odd, 1..31 (the NNF's patch size, or 1)
  float weight_power = 0.6f;  // exponent of the robust weight, >= 0 (0 = plain average)
  float sigma2 = 50.0f;       // per-pixel squared distance scale of the weight (Lab units²), > 0
  void check() const;         // throws InvalidArgument naming the field
};

// Votes `source` (1-4 channels) through `nnf` into a target of the NNF's size.
// Pixels outside `vote_mask` (1 byte per target pixel, 0 = keep; null = vote everywhere)
// and pixels no matched patch covers take `base` (target size, source channels; null = 0).
// Throws InvalidInput for mismatched sizes or channels.
cl::DeviceImage vote(const cl::DeviceImage& source, const Nnf& nnf, const VoteOptions& options,
                     const cl::DeviceImage* base = nullptr, const cl::Buffer* vote_mask = nullptr);

// The same vote with the per-patch weights given: `weights` holds one float per target
// pixel (row-major, >= 0; 0 = that pixel's patch does not vote), e.g. the completion
// weights of inpaint() (kernels/synth/inpaint.cl). The sums are em_vote's.
cl::DeviceImage voteWeighted(const cl::DeviceImage& source, const Nnf& nnf, const cl::Buffer& weights, int patch_size,
                             const cl::DeviceImage* base = nullptr, const cl::Buffer* vote_mask = nullptr);

// A CV_8UC1 mask (nonzero = 1) as a device byte buffer for vote().
cl::Buffer uploadByteMask(cl::Context& ctx, const cv::Mat& mask);

namespace ref {
// The twin: `base` may be empty (0), `vote_mask` (CV_8UC1) may be empty (everywhere).
cv::Mat vote(const cv::Mat& source, const NnfMat& nnf, const VoteOptions& options, const cv::Mat& base = {},
             const cv::Mat& vote_mask = {});
// Twin of voteWeighted: `weights` CV_32FC1 of the field's size.
cv::Mat voteWeighted(const cv::Mat& source, const NnfMat& nnf, const cv::Mat& weights, int patch_size,
                     const cv::Mat& base = {}, const cv::Mat& vote_mask = {});
}  // namespace ref

}  // namespace retex
