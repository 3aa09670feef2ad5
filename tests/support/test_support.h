#pragma once
// Helpers shared by all test executables.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include <catch2/catch.hpp>

namespace retex::test {

namespace fs = std::filesystem;

// The repository root (compiled in).
fs::path sourceDir();
// The build root (compiled in).
fs::path binaryDir();
// ../shared/data relative to the repo root, or $RETEX_DATA_DIR; nullopt when absent.
std::optional<fs::path> dataDir();
// A fresh, empty directory unique to this call, under the build tree; removed when the
// test process exits (RETEX_KEEP_TEST_TMP=1 keeps it for inspection).
fs::path freshTempDir(const std::string& tag);

// Writes / reads a whole file as raw bytes (test fixtures; writeBytes REQUIREs success).
void writeBytes(const fs::path& path, std::string_view bytes);
std::string readBytes(const fs::path& path);

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};
// Runs a shell command line, capturing stdout and stderr separately.
CommandResult runCommand(const std::string& command_line);
// Path of the built `retex` CLI.
fs::path retexBinary();

}  // namespace retex::test

// Skips the rest of a test case (with a visible message) when ../shared/data
// (or the given sub-path of it) is missing. Binds `data` to the data dir path.
#define RETEX_REQUIRE_DATA(data, sub)                                                   \
  auto data##_opt = ::retex::test::dataDir();                                           \
  if (!data##_opt || !std::filesystem::exists(*data##_opt / (sub))) {                   \
    WARN("SKIPPED: shared data not found (" << (sub)                                    \
                                            << "); set RETEX_DATA_DIR or place ../shared/data"); \
    return;                                                                             \
  }                                                                                     \
  const std::filesystem::path data = *data##_opt
