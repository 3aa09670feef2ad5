#pragma once
// Flags every command shares, and the helpers commands use to report results.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cl/context.h"
#include "core/error.h"
#include "core/fs.h"
#include "geom/camera.h"

namespace retex::app {

struct CommonFlags {
  std::string device;       // --device: auto|cpu|gpu|P:D|name substring (default $RETEX_DEVICE or auto)
  std::uint64_t seed = 0;   // --seed: random seed; the same seed gives the same output
  bool quiet = false;       // --quiet: no progress, warnings and errors only
  bool json = false;        // --json: print the summary as JSON on stdout
};

// Adds --device --seed --quiet --json to `cmd`.
void addCommonFlags(CLI::App* cmd, CommonFlags& flags);
// Applies --quiet; call first in every command.
void applyCommonFlags(const CommonFlags& flags);
// The OpenCL context for --device (or RETEX_DEVICE / auto).
std::shared_ptr<cl::Context> openContext(const CommonFlags& flags);
// With `keep` on, openContext returns one context per device spec for the life of the process
// (the `retex batch` worker runs many commands in one process and keeps the OpenCL context,
// its program cache and device memory pool across them). Off by default.
void keepContextsAcrossCommands(bool keep);
// How many OpenCL contexts openContext has created in this process.
int contextsCreated();
// "WxH" -> (W, H), each side 1..16384; otherwise InvalidInput naming `flag`.
std::pair<int, int> parseSizeFlag(const std::string& text, const std::string& flag);
// Whether `flag` (a name of one of `cmd`'s options, e.g. "--block") was given on the command line.
bool given(const CLI::App& cmd, const std::string& flag);
// Options that do not apply are errors: when `flag` was given and `applies` is false, throws
// InvalidInput "<flag> applies only to <condition>" naming the flag (exit 2). One wording for
// every command, e.g. rejectUnless(cmd, "--orientation", pixel, "--method pixel").
void rejectUnless(const CLI::App& cmd, const std::string& flag, bool applies, const std::string& condition);
// --camera SPEC [--camera-image NAME]: a camera JSON file (geom::readCamera), or a COLMAP
// text model (geom/colmap.h): a folder holding cameras.txt and images.txt, or one of the
// two files, with the image chosen by `image` (--camera-image) or a "#NAME" suffix of SPEC
// (not needed when the model holds one image). InvalidInput naming the file for bad files,
// naming --camera-image when it is given with a camera JSON file.
geom::Camera loadCamera(const std::string& spec, const std::string& image);
// The files a --camera SPEC reads, for checkOutputSparesInputs (named `flag`).
std::vector<NamedPath> cameraInputs(const std::string& spec, const std::string& flag = "--camera");
// Adds --camera-image NAME (the image of a COLMAP --camera) to `cmd`.
void addCameraImageOption(CLI::App* cmd, std::string& image);
// Runs a file read; its InvalidInput is re-raised with `flag` as subject and the file in the
// message (one that already names a flag passes through): readFor("--mask", [&] { ... }).
template <typename Fn>
auto readFor(const std::string& flag, Fn&& fn) {
  try {
    return fn();
  } catch (const InvalidInput& e) {
    if (e.subject().rfind("--", 0) == 0) throw;  // already names a flag
    throw InvalidInput(e.subject().empty() ? e.message() : fmt::format("{}: {}", e.subject(), e.message()), flag);
  }
}
// JSON description of a device (for `devices` and summaries).
nlohmann::json deviceJson(const cl::DeviceInfo& d);
// The plane of a mask image read with io::readImage that holds the mask: the image itself when
// it has one channel, its alpha when that varies, else its first channel (a grey or RGB mask).
cv::Mat maskPlane(const cv::Mat& image);

}  // namespace retex::app
