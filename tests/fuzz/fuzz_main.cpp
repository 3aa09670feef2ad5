// libFuzzer main for one entry of fuzz_entries.h, chosen by RETEX_FUZZ_ENTRY (the target
// name, set by tests/fuzz/CMakeLists.txt). Only retex::Error counts as a clean rejection.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string_view>

#include "fuzz_entries.h"

namespace {

void (*entry())(std::string_view) {
  for (const auto& e : retex::fuzz::kEntries)
    if (std::strcmp(e.target, RETEX_FUZZ_ENTRY) == 0) return e.run;
  std::abort();  // a target without an entry: a build mistake
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto run = entry();
  static const bool verbose = std::getenv("RETEX_FUZZ_VERBOSE") != nullptr;  // print why inputs are rejected
  try {
    run(std::string_view(reinterpret_cast<const char*>(data), size));
    if (verbose) std::fprintf(stderr, "accepted\n");
  } catch (const retex::Error& e) {
    if (verbose) std::fprintf(stderr, "rejected: %s\n", e.what());
  }
  return 0;
}
