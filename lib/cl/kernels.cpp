#include "cl/kernels.h"

#include <cstdlib>
#include <filesystem>

#include "cl/embedded.h"
#include "cl/kernel_source.h"
#include "core/error.h"

namespace retex::cl {

KernelSource kernelSource(const std::string& name) {
  if (const char* dir = std::getenv("RETEX_KERNEL_DIR"); dir && *dir) {
    std::filesystem::path root(dir);
    if (!std::filesystem::exists(root / (name + ".cl")))
      throw Error("kernel source not found under RETEX_KERNEL_DIR", (root / (name + ".cl")).string());
    KernelSource ks;
    ks.name = name;
    try {
      ks.source = resolveKernelIncludes(root, name + ".cl");
    } catch (const std::exception& e) {
      throw Error(e.what(), "RETEX_KERNEL_DIR");
    }
    ks.hash = contentHash(ks.source);
    ks.from_disk = true;
    return ks;
  }
  for (std::size_t i = 0; i < detail::kEmbeddedKernelCount; ++i) {
    const auto& k = detail::kEmbeddedKernels[i];
    if (name == k.name) return KernelSource{name, std::string(k.data, k.size), k.hash, false};
  }
  std::string known;
  for (const auto& n : embeddedKernelNames()) known += " " + n;
  throw Error("unknown kernel '" + name + "'; embedded kernels:" + known);
}

std::vector<std::string> embeddedKernelNames() {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < detail::kEmbeddedKernelCount; ++i) names.emplace_back(detail::kEmbeddedKernels[i].name);
  return names;
}

}  // namespace retex::cl
