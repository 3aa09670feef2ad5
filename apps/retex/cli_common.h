#pragma once
// Flags every command shares, and the helpers commands use to report results.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cl/context.h"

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
// "WxH" -> (W, H), each side 1..16384; otherwise InvalidInput naming `flag`.
std::pair<int, int> parseSizeFlag(const std::string& text, const std::string& flag);
// JSON description of a device (for `devices` and summaries).
nlohmann::json deviceJson(const cl::DeviceInfo& d);

}  // namespace retex::app
