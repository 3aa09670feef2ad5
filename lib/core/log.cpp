#include "core/log.h"

#include <atomic>
#include <spdlog/sinks/stdout_color_sinks.h>

namespace retex {

namespace {
std::atomic<bool> g_quiet{false};
}

spdlog::logger& log() {
  static std::shared_ptr<spdlog::logger> logger = [] {
    auto l = spdlog::stderr_color_mt("retex");
    l->set_pattern("[retex] %^%l%$: %v");
    l->set_level(spdlog::level::info);
    return l;
  }();
  return *logger;
}

void setQuiet(bool quiet) {
  g_quiet = quiet;
  log().set_level(quiet ? spdlog::level::warn : spdlog::level::info);
}

bool isQuiet() { return g_quiet; }

}  // namespace retex
