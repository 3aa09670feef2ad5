#pragma once
// Internal to lib/synth: input validation shared by the PatchMatch wrapper and twin.
#include <vector>

#include <opencv2/core.hpp>

#include "synth/patchmatch.h"

namespace retex::detail {

struct ImageShape {
  cv::Size size;
  int channels = 0;  // 0 = not given
};

struct PatchProblem {
  ImageShape source, target, source_guide, target_guide, source_mask, target_mask;
};

// How the kernels see a problem's features.
struct FeatureLayout {
  int colour = 0;  // colour channels used (3 after Lab conversion)
  int guide = 0;   // guide channels
  int nf4 = 1;     // float4s per pixel
};

inline ImageShape shapeOf(const cv::Mat& m) { return m.empty() ? ImageShape{} : ImageShape{m.size(), m.channels()}; }
inline ImageShape shapeOf(const cl::DeviceImage& m) {
  return m.empty() ? ImageShape{} : ImageShape{m.size(), m.channels()};
}

// The descriptor weights of the lower-bound filter (kernels/synth/patchmatch.cl): the
// orthonormal DCT-II DC row (patch values) followed by the first cosine row.
std::vector<float> descriptorWeights(int patch);

// Validates sizes and channel counts (InvalidInput naming the image) and returns the layout.
FeatureLayout checkProblem(const PatchProblem& p, const PatchMatchOptions& options);

}  // namespace retex::detail
