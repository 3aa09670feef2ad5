#pragma once
// Files embedded into the binary at build time by retex-embed.
#include <cstddef>

namespace retex::cl::detail {

struct EmbeddedFile {
  const char* name;    // path relative to its root, kernels without ".cl" ("imgproc/pyramid")
  const char* data;    // bytes (kernels: includes already resolved), NUL-terminated
  std::size_t size;    // number of bytes, without the terminator
  const char* hash;    // kernels: content hash of `data`; blobs: ""
};

extern const EmbeddedFile kEmbeddedKernels[];  // terminated by a {nullptr,...} entry
extern const std::size_t kEmbeddedKernelCount;

}  // namespace retex::cl::detail
