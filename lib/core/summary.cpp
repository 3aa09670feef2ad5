#include "core/summary.h"

#include "core/fs.h"
#include "core/interrupt.h"

namespace retex {

Summary::Summary(std::string command) {
  j_["command"] = std::move(command);
  j_["retex_version"] = RETEX_VERSION;
  j_["timings_ms"] = nlohmann::json::object();
  j_["quality"] = nlohmann::json::object();
  j_["outputs"] = nlohmann::json::object();
}

std::string Summary::stagePoint(const std::string& stage) const {
  std::string point = j_["command"].get<std::string>() + "." + stage;
  for (char& c : point)
    if (c == ' ') c = '_';
  return point;
}

void Summary::addTiming(const std::string& stage, double ms) {
  j_["timings_ms"][stage] = ms;
  // Every stage's end is an interruption point ("<command>.<stage>", spaces as '_').
  stopPoint(stagePoint(stage));
}

void Summary::addQuality(const std::string& name, double value) { j_["quality"][name] = value; }

void Summary::addOutput(const std::string& role, const std::filesystem::path& path) {
  j_["outputs"][role] = path.string();
}

void Summary::write(const std::filesystem::path& path) const { writeFileAtomic(path, j_.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n"); }

ScopedStage::ScopedStage(Summary& summary, std::string stage)
    : summary_(summary), stage_(std::move(stage)), start_(std::chrono::steady_clock::now()) {
  // A scoped stage's start is its interruption point (the destructor must not throw).
  stopPoint(summary_.stagePoint(stage_));
}

// Not addTiming(): a destructor must not throw Interrupted.
ScopedStage::~ScopedStage() { summary_.json()["timings_ms"][stage_] = elapsedMs(); }

double ScopedStage::elapsedMs() const {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
}

}  // namespace retex
