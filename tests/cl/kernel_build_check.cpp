// cl_kernel_build_check: builds every program of kernels/ (from the embedded sources) in
// every define set of kernel_variants.h on the device of RETEX_DEVICE (else auto), through
// the project's own Context::program, and prints one line per build on stdout. Exit 1 on a
// failed build (the BuildError with its log on stderr), 2 when an embedded program is not
// in kernel_variants.h. Run by kernel_build_test.cpp in a child process with a fresh
// POCL_CACHE_DIR, RETEX_CL_CACHE=0 and RETEX_LOG=debug, so every compiler message --
// the build log (which Context sends to the debug log) and what PoCL prints to stderr
// itself ("N warnings generated.") -- can be captured.
//   cl_kernel_build_check --source FILE   builds FILE instead (as program "test/<FILE>"):
//                                         the test of where build logs go.
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <set>
#include <sstream>

#include "cl/context.h"
#include "cl/kernels.h"
#include "kernel_variants.h"

int main(int argc, char** argv) {
  try {
    if (argc == 3 && std::strcmp(argv[1], "--source") == 0) {
      std::ifstream in(argv[2]);
      std::stringstream text;
      text << in.rdbuf();
      auto ctx = retex::cl::Context::create("", "");
      ctx->programFromSource(std::string("test/") + argv[2], text.str(), "test-source", {});
      std::printf("built %s\n", argv[2]);
      return 0;
    }
    std::set<std::string> listed;
    for (const auto& k : retex::test::kernelVariants()) listed.insert(k.program);
    int missing = 0;
    for (const auto& name : retex::cl::embeddedKernelNames())
      if (!listed.count(name)) {
        std::fprintf(stderr, "kernels/%s.cl is not in tests/cl/kernel_variants.h\n", name.c_str());
        ++missing;
      }
    if (missing) return 2;
    auto ctx = retex::cl::Context::create("", "");
    for (const auto& k : retex::test::kernelVariants())
      for (const auto& defines : k.defines) {
        ctx->program(k.program, defines);
        std::printf("built %s (%s)\n", k.program.c_str(), retex::cl::buildOptions(defines).c_str());
        std::fflush(stdout);
      }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
