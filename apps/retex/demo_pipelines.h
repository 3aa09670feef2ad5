#pragma once
// The pipeline stages of `retex demo` (demo_pipelines.cpp).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include <opencv2/core.hpp>

#include "cl/context.h"
#include "core/summary.h"

namespace retex::app {

namespace fs = std::filesystem;

// Writes a preview image into the demo folder and lists it in the summary.
using DemoSave = std::function<void(const std::string& role, const std::string& file, const cv::Mat& image)>;

// Runs synthesis, completion, retexturing, UV charting, textured rendering and export on
// the bundled sample photo (RGBA, alpha = the chair), writing into `out`.
void runDemoPipelines(cl::Context& ctx, const cv::Mat& photo_rgba, std::uint64_t seed, const fs::path& out,
                      Summary& summary, const DemoSave& save);

// The main job (demo_transfer.cpp): photo -> shape transfer of the sample into
// out/transfer/, then propagation to two generated variants of the proxy (written to
// out/collection/) into out/propagate/. `out` is the demo's staging folder, `final_out`
// where it will be once committed (what propagate's summary records as its source).
void runDemoTransfer(cl::Context& ctx, const cv::Mat& photo_rgba, std::uint64_t seed, const fs::path& out,
                     const fs::path& final_out, Summary& summary);

// Video retexturing (demo_video.cpp): a 24-frame clip made from the sample photo under a known
// motion, retextured from two key frames: retexture_video.mp4 and retexture_video_sheet.png.
void runDemoVideo(cl::Context& ctx, const cv::Mat& photo_rgba, std::uint64_t seed, const fs::path& out,
                  Summary& summary, const DemoSave& save);
// Volumetric illustration (demo_volume.cpp): the generated fruit model cut, its cross-section
// synthesized and the cut model exported into out/volume/.
void runDemoVolume(cl::Context& ctx, std::uint64_t seed, const fs::path& out, Summary& summary);
// Colorization of the sample photo onto its proxy (demo_colorize.cpp), into out/colorize/.
void runDemoColorize(cl::Context& ctx, const cv::Mat& photo_rgba, std::uint64_t seed, const fs::path& out, Summary& summary);
// Object insertion (demo_insert.cpp): a generated box on the seat of the chair of
// out/transfer/ (runDemoTransfer first), lit by its estimated lights, into out/insert/.
void runDemoInsert(cl::Context& ctx, const cv::Mat& photo_rgba, const fs::path& out, Summary& summary);

}  // namespace retex::app
