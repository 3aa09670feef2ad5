#include "cli_common.h"

#include <map>

#include "core/error.h"
#include "core/log.h"
#include "core/memory.h"
#include "geom/colmap.h"

namespace retex::app {

void addCommonFlags(CLI::App* cmd, CommonFlags& flags) {
  cmd->add_option("--device", flags.device, "OpenCL device: auto|cpu|gpu|P:D|name substring (env RETEX_DEVICE)");
  cmd->add_option("--seed", flags.seed, "Random seed (same seed, same result)");
  cmd->add_flag("--quiet", flags.quiet, "Only warnings and errors; no progress");
  cmd->add_flag("--json", flags.json, "Print the summary as JSON on stdout");
}

void applyCommonFlags(const CommonFlags& flags) { setQuiet(flags.quiet); }

namespace {
bool g_keep_contexts = false;
int g_contexts_created = 0;
std::map<std::string, std::shared_ptr<cl::Context>>& keptContexts() {
  static std::map<std::string, std::shared_ptr<cl::Context>> contexts;
  return contexts;
}
}  // namespace

int contextsCreated() { return g_contexts_created; }

void keepContextsAcrossCommands(bool keep) {
  g_keep_contexts = keep;
  if (!keep) keptContexts().clear();
}

std::shared_ptr<cl::Context> openContext(const CommonFlags& flags) {
  std::string source = "--device";
  std::string spec = flags.device;
  if (spec.empty()) {
    std::string from;
    spec = cl::defaultDeviceSpec(&from);
    source = from == "RETEX_DEVICE" ? "RETEX_DEVICE" : "--device";
  }
  if (!g_keep_contexts) {
    auto ctx = cl::Context::create(spec, source);
    ++g_contexts_created;
    return ctx;
  }
  auto& kept = keptContexts()[spec];
  if (!kept) {
    kept = cl::Context::create(spec, source);
    ++g_contexts_created;
  }
  return kept;
}

std::pair<int, int> parseSizeFlag(const std::string& text, const std::string& flag) {
  const size_t x = text.find_first_of("xX");
  auto number = [&](const std::string& s) {
    RETEX_CHECK_INPUT(!s.empty() && s.size() <= 6 && s.find_first_not_of("0123456789") == std::string::npos, flag,
                      "size must be WxH with positive integers, got '{}'", text);
    return std::stoi(s);
  };
  RETEX_CHECK_INPUT(x != std::string::npos, flag, "size must be WxH, got '{}'", text);
  const int w = number(text.substr(0, x)), h = number(text.substr(x + 1));
  RETEX_CHECK_INPUT(w >= 1 && h >= 1 && w <= kMaxImageSide && h <= kMaxImageSide, flag,
                    "size must be between 1x1 and {}x{}, got '{}'", kMaxImageSide, kMaxImageSide, text);
  return {w, h};
}

bool given(const CLI::App& cmd, const std::string& flag) {
  const CLI::Option* opt = cmd.get_option_no_throw(flag);
  RETEX_CHECK(opt != nullptr, "given: '{}' is not an option of '{}'", flag, cmd.get_name());
  return opt->count() > 0;
}

void rejectUnless(const CLI::App& cmd, const std::string& flag, bool applies, const std::string& condition) {
  RETEX_CHECK_INPUT(applies || !given(cmd, flag), flag, "{} applies only to {}", flag, condition);
}

geom::Camera loadCamera(const std::string& spec, const std::string& image) {
  if (const auto colmap = geom::colmapSource(spec, image, "--camera")) return geom::readColmapCamera(*colmap);
  RETEX_CHECK_INPUT(image.empty(), "--camera-image",
                    "--camera-image applies only to a COLMAP --camera (a folder holding cameras.txt and images.txt, or "
                    "images.txt)");
  return geom::readCamera(spec);
}

std::vector<NamedPath> cameraInputs(const std::string& spec, const std::string& flag) {
  if (spec.empty()) return {};
  try {
    if (const auto colmap = geom::colmapSource(spec, "", flag)) return {{colmap->cameras, flag}, {colmap->images, flag}};
  } catch (const InvalidInput&) {
    // A malformed spec is reported when the camera is loaded.
  }
  return {{spec, flag}};
}

void addCameraImageOption(CLI::App* cmd, std::string& image) {
  cmd->add_option("--camera-image", image,
                  "With a COLMAP --camera (sparse/ folder or images.txt): the image whose camera to use (its NAME in "
                  "images.txt; also --camera PATH#NAME)");
}

nlohmann::json deviceJson(const cl::DeviceInfo& d) {
  return {{"id", d.id()},
          {"platform", d.platform_name},
          {"platform_version", d.platform_version},
          {"name", d.name},
          {"vendor", d.vendor},
          {"type", d.type},
          {"driver_version", d.driver_version},
          {"device_version", d.device_version},
          {"opencl_c_version", d.opencl_c_version},
          {"compute_units", d.compute_units},
          {"global_mem_bytes", d.global_mem},
          {"max_alloc_bytes", d.max_alloc},
          {"local_mem_bytes", d.local_mem},
          {"max_work_group_size", d.max_work_group}};
}

cv::Mat maskPlane(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  std::vector<cv::Mat> planes;
  cv::split(image, planes);
  if (image.channels() == 4) {
    double lo, hi;
    cv::minMaxLoc(planes[3], &lo, &hi);
    if (lo != hi) return planes[3];
  }
  return planes[0];
}

}  // namespace retex::app
