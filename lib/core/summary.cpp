#include "core/summary.h"

#include "core/fs.h"

namespace retex {

Summary::Summary(std::string command) {
  j_["command"] = std::move(command);
  j_["retex_version"] = RETEX_VERSION;
  j_["timings_ms"] = nlohmann::json::object();
  j_["quality"] = nlohmann::json::object();
  j_["outputs"] = nlohmann::json::object();
}

void Summary::addTiming(const std::string& stage, double ms) { j_["timings_ms"][stage] = ms; }

void Summary::addQuality(const std::string& name, double value) { j_["quality"][name] = value; }

void Summary::addOutput(const std::string& role, const std::filesystem::path& path) {
  j_["outputs"][role] = path.string();
}

void Summary::write(const std::filesystem::path& path) const { writeFileAtomic(path, j_.dump(2) + "\n"); }

ScopedStage::ScopedStage(Summary& summary, std::string stage)
    : summary_(summary), stage_(std::move(stage)), start_(std::chrono::steady_clock::now()) {}

ScopedStage::~ScopedStage() { summary_.addTiming(stage_, elapsedMs()); }

double ScopedStage::elapsedMs() const {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
}

}  // namespace retex
