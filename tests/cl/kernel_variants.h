#pragma once
// Every program of kernels/ with the define sets the library builds it with (one per
// branch of its #if's), for the warning-free build check (kernel_build_test.cpp,
// kernel_build_check.cpp). A program missing here fails the check: add it with its defines.
#include <string>
#include <vector>

#include "cl/context.h"

namespace retex::test {

struct KernelVariants {
  std::string program;              // "synth/quilt" (kernels/synth/quilt.cl)
  std::vector<cl::Defines> defines; // each one build
};

inline std::vector<KernelVariants> kernelVariants() {
  auto product = [](const std::string& a, const std::vector<std::string>& av, const std::string& b,
                    const std::vector<std::string>& bv) {
    std::vector<cl::Defines> out;
    for (const auto& x : av)
      for (const auto& y : bv) out.push_back({{a, x}, {b, y}});
    return out;
  };
  auto each = [](const std::string& a, const std::vector<std::string>& av) {
    std::vector<cl::Defines> out;
    for (const auto& x : av) out.push_back({{a, x}});
    return out;
  };
  std::vector<cl::Defines> pixel;
  for (const char* frames : {"0", "1"})
    for (const char* control : {"0", "1"}) pixel.push_back({{"DIMS", "8"}, {"FRAMES", frames}, {"CONTROL", control}});
  pixel.push_back({{"DIMS", "8"}, {"FRAMES", "1"}, {"CONTROL", "1"}, {"MASK", "1"}});  // target masks (volume cuts)
  std::vector<cl::Defines> patchmatch = {
      {{"CH", "3"}, {"CC", "3"}, {"GCH", "0"}, {"NF4", "1"}},         // pm_pack, colour only
      {{"CH", "3"}, {"CC", "3"}, {"GCH", "2"}, {"NF4", "2"}},         // pm_pack with guide channels
      {{"PATCH_SIZE", "7"}, {"NF4", "1"}, {"SMASK", "0"}},            // the passes
      {{"PATCH_SIZE", "3"}, {"NF4", "2"}, {"SMASK", "1"}},            // with a source mask
      {{"PATCH_SIZE", "15"}, {"NF4", "1"}, {"SMASK", "0"}},
  };
  return {
      {"colorize/cpd", {{}}},  // colorize: Coherent Point Drift E-step
      {"geom/raster", product("ORTHO", {"0", "1"}, "RT_INT64", {"0", "1"})},
      {"geom/raycast", {{}}},  // ray casting: closest hit through the BVH (SDF rays)
      {"geom/shade", each("ORTHO", {"0", "1"})},
      {"geom/textured", each("ORTHO", {"0", "1"})},
      {"imgproc/color", each("CH", {"1", "3", "4"})},
      {"imgproc/pyramid", each("CH", {"1", "2", "3", "4"})},
      {"imgproc/resample", product("CH", {"1", "3", "4"}, "BORDER", {"0", "1", "2"})},
      {"solve/multigrid", {{}}},
      {"synth/inpaint", {{}}},
      {"synth/patchmatch", patchmatch},
      {"synth/pixel", pixel},
      {"synth/quilt", {{}}},
      {"synth/vote", each("CH", {"1", "2", "3", "4"})},
      {"video/flow", {{}}},
      {"video/track", {{}}},
      // Bilateral trajectory smoothing: every lane width, both fit degrees, auto and fixed sigma_r, one-sided fits.
      {"video/trajectory", {{{"LANES", "1"}, {"DEGREE", "2"}, {"AUTO_SIGMA", "1"}},
                            {{"LANES", "4"}, {"DEGREE", "1"}, {"AUTO_SIGMA", "0"}},
                            {{"LANES", "8"}, {"DEGREE", "2"}, {"AUTO_SIGMA", "0"}},
                            {{"LANES", "16"}, {"DEGREE", "2"}, {"AUTO_SIGMA", "1"}},
                            {{"LANES", "16"}, {"DEGREE", "1"}, {"AUTO_SIGMA", "0"}},
                            {{"LANES", "16"}, {"DEGREE", "2"}, {"AUTO_SIGMA", "1"}, {"ONE_SIDED", "1"}},
                            {{"LANES", "1"}, {"DEGREE", "1"}, {"AUTO_SIGMA", "0"}, {"ONE_SIDED", "1"}}}},
  };
}

}  // namespace retex::test
