#pragma once
// File-system helpers: every output is written to a temporary file next to its
// destination and renamed into place, so a crash never leaves a half-written file.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace retex {

namespace fs = std::filesystem;

// A temporary sibling of `target` ("<dir>/.<name>.tmp-<pid>-<n>"), removed on
// destruction unless commit() renamed it onto `target`.
class AtomicFile {
 public:
  explicit AtomicFile(fs::path target);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const fs::path& tempPath() const { return temp_; }
  const fs::path& target() const { return target_; }
  // Renames the temporary file onto the target (atomic on POSIX). Throws retex::Error.
  void commit();

 private:
  fs::path target_, temp_;
  bool committed_ = false;
};

// Writes `bytes` to `path` atomically; creates parent directories. Throws retex::Error.
void writeFileAtomic(const fs::path& path, std::string_view bytes);
void writeFileAtomic(const fs::path& path, const std::vector<std::uint8_t>& bytes);

// Reads a whole file; throws retex::InvalidInput naming the path when it cannot be read.
std::string readFile(const fs::path& path);

// Creates `dir` (and parents); throws retex::Error naming it on failure.
void ensureDirectory(const fs::path& dir);

}  // namespace retex
