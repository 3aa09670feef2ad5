#pragma once
// The sample scene bundled into the binary (apps/retex/sample/, see ATTRIBUTION.md).
#include <string>
#include <string_view>
#include <vector>

namespace retex::sample {

// Bytes of a bundled file, e.g. "pello_permissive/photo.png"; throws retex::Error if absent.
std::string_view file(const std::string& name);
std::vector<std::string> names();

}  // namespace retex::sample
