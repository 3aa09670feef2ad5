#include "sample.h"

#include "cl/embedded.h"
#include "core/error.h"

namespace retex::sample {
namespace detail {
extern const ::retex::cl::detail::EmbeddedFile kBlobs[];
extern const std::size_t kBlobCount;
}  // namespace detail

std::string_view file(const std::string& name) {
  for (std::size_t i = 0; i < detail::kBlobCount; ++i)
    if (name == detail::kBlobs[i].name) return {detail::kBlobs[i].data, detail::kBlobs[i].size};
  throw Error("bundled sample file '" + name + "' is missing from this build");
}

std::vector<std::string> names() {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < detail::kBlobCount; ++i) out.emplace_back(detail::kBlobs[i].name);
  return out;
}

}  // namespace retex::sample
