#pragma once
// On-disk cache of compiled program binaries.
//
// Key: device name + vendor + driver version + platform version + source hash +
// build options (which carry the -D defines). File: <dir>/<fnv64(key)>.bin holding
//   "RETEXCL1" | u32 key length | key | u64 binary length | u64 fnv64(binary) | binary
// Every field is validated on load; a file that is truncated, corrupt, written for
// another key, or rejected by the driver is deleted and the program rebuilt from
// source. Writes go to a temp file and are renamed into place.
// Directory: $RETEX_CL_CACHE_DIR, else $XDG_CACHE_HOME/retex/cl, else ~/.cache/retex/cl.
// RETEX_CL_CACHE=0 disables the disk cache.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace retex::cl {

class DiskProgramCache {
 public:
  // Reads the environment; disabled() when RETEX_CL_CACHE=0 or no directory can be found.
  DiskProgramCache();
  explicit DiskProgramCache(std::filesystem::path dir);  // explicit directory (tests)

  bool enabled() const { return !dir_.empty(); }
  const std::filesystem::path& directory() const { return dir_; }
  std::filesystem::path pathFor(const std::string& key) const;

  // The cached binary for `key`, or nullopt (absent or invalid; invalid files are removed).
  std::optional<std::vector<unsigned char>> load(const std::string& key) const;
  // Stores atomically; failures are logged, never thrown (the cache is an optimization).
  void store(const std::string& key, const std::vector<unsigned char>& binary) const;
  // Removes the entry (after the driver rejected a binary).
  void remove(const std::string& key) const;

 private:
  std::filesystem::path dir_;
};

}  // namespace retex::cl
