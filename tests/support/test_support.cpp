#include "support/test_support.h"

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace retex::test {

fs::path sourceDir() { return RETEX_TEST_SOURCE_DIR; }
fs::path binaryDir() { return RETEX_TEST_BINARY_DIR; }

std::optional<fs::path> dataDir() {
  if (const char* env = std::getenv("RETEX_DATA_DIR"); env && *env) {
    if (fs::is_directory(env)) return fs::path(env);
    return std::nullopt;
  }
  fs::path p = sourceDir().parent_path() / "shared" / "data";
  if (fs::is_directory(p)) return p;
  return std::nullopt;
}

namespace {
// Removes this process's temp dirs at exit (keep them with RETEX_KEEP_TEST_TMP=1).
struct TempDirRegistry {
  std::vector<fs::path> dirs;
  ~TempDirRegistry() {
    const char* keep = std::getenv("RETEX_KEEP_TEST_TMP");
    if (keep && std::string(keep) == "1") return;
    std::error_code ec;
    for (const auto& d : dirs) fs::remove_all(d, ec);
  }
};
TempDirRegistry& registry() {
  static TempDirRegistry r;
  return r;
}
}  // namespace

fs::path freshTempDir(const std::string& tag) {
  static std::atomic<int> counter{0};
  fs::path dir = binaryDir() / "test-tmp" /
                 (tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  fs::remove_all(dir);
  fs::create_directories(dir);
  registry().dirs.push_back(dir);
  return dir;
}

void writeBytes(const fs::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  REQUIRE(out.good());
}

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

CommandResult runCommand(const std::string& command_line) {
  fs::path dir = freshTempDir("cmd");
  fs::path out = dir / "stdout", err = dir / "stderr";
  std::string full = "(" + command_line + ") >'" + out.string() + "' 2>'" + err.string() + "' </dev/null";
  int status = std::system(full.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = readBytes(out);
  r.err = readBytes(err);
  fs::remove_all(dir);
  return r;
}

fs::path retexBinary() { return binaryDir() / "apps" / "retex" / "retex"; }

}  // namespace retex::test
