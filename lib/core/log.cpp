#include "core/log.h"

#include <atomic>
#include <cstdlib>
#include <string>
#include <spdlog/sinks/stdout_color_sinks.h>

namespace retex {

namespace {
std::atomic<bool> g_quiet{false};
// RETEX_LOG=debug: debug messages too (e.g. kernel build logs).
bool debugRequested() {
  const char* v = std::getenv("RETEX_LOG");
  return v && std::string(v) == "debug";
}
}

spdlog::logger& log() {
  static std::shared_ptr<spdlog::logger> logger = [] {
    auto l = spdlog::stderr_color_mt("retex");
    l->set_pattern("[retex] %^%l%$: %v");
    l->set_level(debugRequested() ? spdlog::level::debug : spdlog::level::info);
    return l;
  }();
  return *logger;
}

void setQuiet(bool quiet) {
  g_quiet = quiet;
  log().set_level(quiet ? spdlog::level::warn : debugRequested() ? spdlog::level::debug : spdlog::level::info);
}

bool isQuiet() { return g_quiet; }

}  // namespace retex
