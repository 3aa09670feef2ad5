#pragma once
// Kernel source handling shared by the build-time embedder and the runtime
// RETEX_KERNEL_DIR override: `#include "common/x.clh"` resolution with #line
// markers, and the content hash that keys the program cache.
// Plain C++ only (no OpenCL), so the embed tool can use it at build time.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace retex::cl {

// 64-bit FNV-1a of `data`, as 16 lowercase hex digits.
std::string contentHash(std::string_view data);
std::uint64_t fnv1a64(std::string_view data, std::uint64_t seed = 0xcbf29ce484222325ull);

// Reads `root/name` and splices every `#include "relative/path"` (relative to
// `root`) in place, recursively, each include once (later repeats are dropped, like
// #pragma once). `#line N "file"` markers keep build-log line numbers pointing at
// the original files. Throws std::runtime_error on a missing file or an include cycle.
std::string resolveKernelIncludes(const std::filesystem::path& root, const std::string& name);

}  // namespace retex::cl
