#pragma once
// Run summary: inputs, options, device, per-stage timings and quality figures,
// written as summary.json (atomically) and printable for --json.
#include <chrono>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace retex {

class Summary {
 public:
  explicit Summary(std::string command);
  nlohmann::json& json() { return j_; }
  const nlohmann::json& json() const { return j_; }
  // Records the wall time of one stage in milliseconds under "timings_ms"; then the stage's
  // end is a stopPoint("<command>.<stage>") (core/interrupt.h): it may throw Interrupted.
  void addTiming(const std::string& stage, double ms);
  // Records a quality figure under "quality".
  void addQuality(const std::string& name, double value);
  // Records an output file (path relative to the summary's directory when possible).
  void addOutput(const std::string& role, const std::filesystem::path& path);
  // Writes summary.json-style output atomically.
  void write(const std::filesystem::path& path) const;
  // "<command>.<stage>" with spaces as '_': the stage's stopPoint name.
  std::string stagePoint(const std::string& stage) const;

 private:
  nlohmann::json j_;
};

// Measures one stage: `ScopedStage s(summary, "pyramid");` records on destruction. Its
// start is the stage's interruption point ("<command>.<stage>", like addTiming's end).
class ScopedStage {
 public:
  ScopedStage(Summary& summary, std::string stage);
  ~ScopedStage();
  double elapsedMs() const;

 private:
  Summary& summary_;
  std::string stage_;
  std::chrono::steady_clock::time_point start_;
};

// Simple stopwatch in milliseconds.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double ms() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  }
  void reset() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace retex
