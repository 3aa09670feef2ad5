#pragma once
// The kernel registry: include-resolved sources embedded at build time, or read
// from $RETEX_KERNEL_DIR (the kernels/ tree) for editing without rebuilding.
#include <string>
#include <vector>

namespace retex::cl {

struct KernelSource {
  std::string name;    // "imgproc/pyramid" (path under kernels/ without .cl)
  std::string source;  // includes resolved, #line markers in place
  std::string hash;    // content hash of `source` (program-cache key part)
  bool from_disk = false;
};

// Looks a kernel up by name; throws retex::Error listing the known names if absent,
// or naming the file when RETEX_KERNEL_DIR is set and it cannot be read.
KernelSource kernelSource(const std::string& name);
// Names of all embedded kernels.
std::vector<std::string> embeddedKernelNames();

}  // namespace retex::cl
