#pragma once
// The patch-synthesis drivers' two backends (internal to lib/synth): the device (kernels) and
// the host twins (retex::ref, the benchmarks' baseline). The same calls and the same random
// numbers, so a driver templated on them runs the same algorithm either way:
// synthesizeTexture / ref::synthesizeTexture (optimize.cpp), inpaint / ref::inpaint (inpaint.cpp).
#include <opencv2/core.hpp>

#include "cl/context.h"
#include "cl/device_image.h"
#include "imgproc/pyramid.h"
#include "synth/inpaint.h"
#include "synth/patchmatch.h"
#include "synth/quilt.h"
#include "synth/vote.h"

namespace retex::synth_detail {

struct DeviceBackend {
  using Image = cl::DeviceImage;
  using Field = Nnf;
  using Inputs = PatchMatchInputs;
  cl::Context& ctx;
  Image upload(const cv::Mat& m) const { return cl::DeviceImage::upload(ctx, m); }
  cv::Mat download(const Image& i) const { return i.download(); }
  Image down(const Image& i) const { return pyrDown(i); }
  Image up(const Image& i, cv::Size s) const { return pyrUp(i, s); }
  Image zeros(cv::Size s) const {
    Image z(ctx, s.width, s.height, 3);
    z.buffer().fillZero();
    return z;
  }
  Field field(const NnfMat& f) const { return Nnf::upload(ctx, f); }
  NnfMat fieldMat(const Field& f) const { return f.download(); }
  Inputs guides(const cv::Mat& source, const cv::Mat& target) const {
    Inputs in;
    in.source_guide = upload(source);
    in.target_guide = upload(target);
    return in;
  }
  QuiltResult quilt(const cv::Mat& e, cv::Size s, const QuiltOptions& o, const QuiltGuides* g) const {
    return g ? retex::quilt(ctx, e, s, o, *g) : retex::quilt(ctx, e, s, o);
  }
  Field match(const Image& s, const Image& t, const PatchMatchOptions& o, Rng& rng, const Inputs& in,
              const Field* init) const {
    return patchmatch(s, t, o, rng, in, init);
  }
  // A source prepared once for several match calls (inpaint: one level's EM iterations).
  using Source = PatchMatchSource;
  Source prepare(const Image& s, const PatchMatchOptions& o, const Inputs& in) const {
    return preparePatchMatchSource(s, o, in);
  }
  Field match(const Source& s, const Image& t, const PatchMatchOptions& o, Rng& rng, const Inputs& in,
              const Field* init) const {
    return patchmatch(s, t, o, rng, in, init);
  }
  Image vote(const Image& s, const Field& f, const VoteOptions& o, const Image* base) const {
    return retex::vote(s, f, o, base);
  }
  // Completion (inpaint.cpp): vote masks, Wexler's weights, the weighted vote.
  using Mask = cl::Buffer;
  using Weights = cl::Buffer;
  Mask byteMask(const cv::Mat& m) const { return uploadByteMask(ctx, m); }
  Image vote(const Image& s, const Field& f, const VoteOptions& o, const Image& base, const Mask& mask) const {
    return retex::vote(s, f, o, &base, &mask);
  }
  Weights weights(const Field& f, const Image& depth, float sigma2, float gamma) const {
    return completionWeights(f, depth, sigma2, gamma);
  }
  Image voteWeighted(const Image& s, const Field& f, const Weights& w, int p, const Image& base, const Mask& mask) const {
    return retex::voteWeighted(s, f, w, p, &base, &mask);
  }
};

struct HostBackend {
  using Image = cv::Mat;
  using Field = NnfMat;
  using Inputs = ref::PatchMatchInputs;
  Image upload(const cv::Mat& m) const { return m.clone(); }
  cv::Mat download(const Image& i) const { return i.clone(); }
  Image down(const Image& i) const { return ref::pyrDown(i); }
  Image up(const Image& i, cv::Size s) const { return ref::pyrUp(i, s); }
  Image zeros(cv::Size s) const { return cv::Mat::zeros(s, CV_32FC3); }
  Field field(const NnfMat& f) const { return f; }
  NnfMat fieldMat(const Field& f) const { return f; }
  Inputs guides(const cv::Mat& source, const cv::Mat& target) const {
    Inputs in;
    in.source_guide = source;
    in.target_guide = target;
    return in;
  }
  QuiltResult quilt(const cv::Mat& e, cv::Size s, const QuiltOptions& o, const QuiltGuides* g) const {
    return g ? ref::quilt(e, s, o, *g) : ref::quilt(e, s, o);
  }
  Field match(const Image& s, const Image& t, const PatchMatchOptions& o, Rng& rng, const Inputs& in,
              const Field* init) const {
    return ref::patchmatch(s, t, o, rng, in, init);
  }
  struct Source {
    cv::Mat image;
  };
  Source prepare(const Image& s, const PatchMatchOptions&, const Inputs&) const { return {s}; }
  Field match(const Source& s, const Image& t, const PatchMatchOptions& o, Rng& rng, const Inputs& in,
              const Field* init) const {
    return ref::patchmatch(s.image, t, o, rng, in, init);
  }
  Image vote(const Image& s, const Field& f, const VoteOptions& o, const Image* base) const {
    return ref::vote(s, f, o, base ? *base : cv::Mat());
  }
  using Mask = cv::Mat;
  using Weights = cv::Mat;
  Mask byteMask(const cv::Mat& m) const { return m != 0; }
  Image vote(const Image& s, const Field& f, const VoteOptions& o, const Image& base, const Mask& mask) const {
    return ref::vote(s, f, o, base, mask);
  }
  Weights weights(const Field& f, const Image& depth, float sigma2, float gamma) const {
    return ref::completionWeights(f, depth, sigma2, gamma);
  }
  Image voteWeighted(const Image& s, const Field& f, const Weights& w, int p, const Image& base, const Mask& mask) const {
    return ref::voteWeighted(s, f, w, p, base, mask);
  }
};

}  // namespace retex::synth_detail
