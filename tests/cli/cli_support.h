#pragma once
// Helpers shared by the CLI test files: running the built `retex`, and the checks
// every bad-input run must pass.
#include <filesystem>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/test_support.h"

namespace retex::test {

inline std::string quote(const fs::path& p) {
  std::string q(1, '\'');  // built up piecewise: g++ 12 warns (-Wrestrict, a false positive) on "'" + string
  q += p.string();
  q += '\'';
  return q;
}

// Runs `retex <args>` (args are passed to the shell as written).
inline CommandResult retex(const std::string& args) { return runCommand(quote(retexBinary()) + " " + args); }

// Runs `retex <args>` with the working directory `dir`.
inline CommandResult retexIn(const fs::path& dir, const std::string& args) {
  return runCommand("cd " + quote(dir) + " && " + quote(retexBinary()) + " " + args);
}

inline std::string firstLine(const std::string& s) { return s.substr(0, s.find('\n')); }

inline bool startsWith(const std::string& s, std::string_view prefix) { return s.rfind(prefix, 0) == 0; }

inline nlohmann::json parseJson(const std::string& text) {
  nlohmann::json j;
  REQUIRE_NOTHROW(j = nlohmann::json::parse(text));
  return j;
}

// Names in `dir` (not recursive), for "nothing was written" checks.
inline std::set<std::string> listDir(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

// Files anywhere under `dir` whose name starts with '.' (left-over temporaries).
inline std::vector<std::string> hiddenFiles(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (startsWith(e.path().filename().string(), ".")) out.push_back(e.path().string());
  return out;
}

// The checks every bad-input run must pass: exit 2, one "error: ... (<subject>...)" line first.
inline void requireBadInput(const CommandResult& r, const std::string& subject, const std::string& needle) {
  INFO("stdout: " << r.out);
  INFO("stderr: " << r.err);
  CHECK(r.exit_code == 2);
  CHECK(startsWith(r.err, "error: "));
  CHECK(firstLine(r.err).find("(" + subject) != std::string::npos);
  CHECK(r.err.find(needle) != std::string::npos);
}

}  // namespace retex::test
