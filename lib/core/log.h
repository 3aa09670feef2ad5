#pragma once
// Logging: one spdlog logger writing to stderr. --quiet lowers it to warnings.
#include <spdlog/spdlog.h>

namespace retex {

// The project's logger ("retex", stderr, "[retex] level: message").
spdlog::logger& log();
// Quiet mode: only warnings and errors; also disables progress bars.
void setQuiet(bool quiet);
bool isQuiet();

}  // namespace retex
