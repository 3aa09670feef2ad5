// Issue 19, item 6: every kernel builds without a warning. The OpenCL device's own build
// (a child process with a fresh POCL_CACHE_DIR and RETEX_CL_CACHE=0, so nothing comes from
// a cache; its stdout and stderr captured: PoCL prints "N warnings generated." itself), and
// clang's OpenCL front end for the x86 CPUs PoCL may compile for (AVX-512, AVX2, no AVX),
// which catches what only another CPU would warn about. Build logs go to the debug log.
#include <algorithm>
#include <cctype>
#include <string>

#include "cl/kernels.h"
#include "kernel_variants.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// The helper run with a fresh PoCL cache, no retex cache and the debug log on.
CommandResult runHelper(const fs::path& tmp, const std::string& args, bool debug = true) {
  return runCommand("POCL_CACHE_DIR=" + quoted(tmp / "pocl") + " XDG_CACHE_HOME=" + quoted(tmp / "xdg") +
                    " RETEX_CL_CACHE=0" + (debug ? " RETEX_LOG=debug " : " ") + quoted(RETEX_KERNEL_BUILD_CHECK) +
                    " " + args);
}

size_t variantCount() {
  size_t n = 0;
  for (const auto& k : kernelVariants()) n += k.defines.size();
  return n;
}

}  // namespace

TEST_CASE("every kernel builds on the OpenCL device without a warning, from a fresh cache", "[cl][kernel][slow]") {
  const fs::path tmp = freshTempDir("kernel_build");
  const CommandResult r = runHelper(tmp, "");
  INFO("stdout:\n" << r.out);
  INFO("stderr:\n" << r.err);
  REQUIRE(r.exit_code == 0);
  size_t built = 0;
  for (size_t at = 0; (at = r.out.find("built ", at)) != std::string::npos; ++at) ++built;
  CHECK(built == variantCount());
  CHECK(lower(r.out).find("warning") == std::string::npos);
  CHECK(lower(r.err).find("warning") == std::string::npos);
  CHECK(r.err.find("build log") == std::string::npos);  // no compiler message at all
}

TEST_CASE("every kernel compiles without a warning in clang for AVX-512, AVX2 and pre-AVX x86 CPUs",
          "[cl][kernel][slow]") {
  std::string clang;
  for (const char* c : {"clang-15", "clang-14", "clang"})
    if (runCommand(std::string("command -v ") + c + " >/dev/null").exit_code == 0) {
      clang = c;
      break;
    }
  if (clang.empty()) {
    WARN("SKIPPED: no clang on PATH (the device build above still runs)");
    return;
  }
  const fs::path tmp = freshTempDir("kernel_clang");
  size_t compiled = 0;
  for (const auto& k : kernelVariants()) {
    const cl::KernelSource src = cl::kernelSource(k.program);
    std::string file_name = k.program;
    std::replace(file_name.begin(), file_name.end(), '/', '_');
    const fs::path file = tmp / (file_name + ".cl");
    writeBytes(file, src.source);
    for (const auto& defines : k.defines)
      for (const char* cpu : {"skylake-avx512", "haswell", "x86-64"}) {
        std::string flags;
        for (const auto& [name, value] : defines) flags += " -D" + name + (value.empty() ? "" : "=" + value);
        const CommandResult r =
            runCommand(clang + " -x cl -cl-std=CL1.2 -target x86_64-unknown-linux-gnu -march=" + cpu +
                       " -Xclang -finclude-default-header -c -emit-llvm -O0 -o /dev/null" + flags + " " + quoted(file));
        CAPTURE(k.program, flags, cpu);
        INFO(r.err);
        CHECK(r.exit_code == 0);
        CHECK(lower(r.err).find("warning") == std::string::npos);
        ++compiled;
      }
  }
  CHECK(compiled == 3 * variantCount());
}

TEST_CASE("a build log goes to the debug log, or into the BuildError of a failed build", "[cl][kernel]") {
  const fs::path tmp = freshTempDir("kernel_build_log");
  // Warns (self-comparison) but builds.
  writeBytes(tmp / "warns.cl", "kernel void f(global int* a) { int b = a[0]; a[1] = (b == b); }\n");
  const CommandResult quiet = runHelper(tmp, "--source " + quoted(tmp / "warns.cl"), false);
  INFO(quiet.err);
  REQUIRE(quiet.exit_code == 0);
  CHECK(quiet.err.find("self-comparison") == std::string::npos);  // not on stderr by default
  const CommandResult debug = runHelper(tmp, "--source " + quoted(tmp / "warns.cl"), true);
  INFO(debug.err);
  REQUIRE(debug.exit_code == 0);
  if (debug.err.find("build log") == std::string::npos) {
    WARN("SKIPPED the debug-log half: this device's compiler gives no build log for a warning");
  } else {
    CHECK(debug.err.find("debug: build log of kernels/test/") != std::string::npos);
    CHECK(debug.err.find("self-comparison") != std::string::npos);
  }
  // Does not build: the log is in the error.
  writeBytes(tmp / "fails.cl", "kernel void f(global int* a) { a[0] = undeclared_name; }\n");
  const CommandResult failed = runHelper(tmp, "--source " + quoted(tmp / "fails.cl"), false);
  INFO(failed.err);
  CHECK(failed.exit_code == 1);
  CHECK(failed.err.find("undeclared_name") != std::string::npos);
}

}  // namespace retex::test
