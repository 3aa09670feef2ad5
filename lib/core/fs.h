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

// Temporary names: "<dir>/.<name>.<tag>-<pid>[-<n>]". A name too long for the file-name
// limit with that suffix is shortened (its first bytes, '~', a hash), so any valid target
// name gets a valid temporary name.
fs::path temporarySibling(const fs::path& target, std::string_view tag, long counter = -1);

// Removes the temporaries ("<dir>/.<name>.tmp-<pid>[-<n>]", ".old-" likewise) that a
// process which no longer runs left in `dir` (killed with SIGKILL, power loss). A stale
// ".<name>.old-<pid>" whose <name> is missing is a previous output caught half replaced:
// it is renamed back. Each folder is swept once per process; errors are ignored.
void removeStaleTemporaries(const fs::path& dir);

// A temporary sibling of `target` (temporarySibling(target, "tmp", n)), removed on
// destruction unless commit() renamed it onto `target`. Registered for interruption
// (core/interrupt.h); the parent folder's stale temporaries are swept first.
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

// An output folder written in a temporary sibling (".<name>.tmp-<pid>") and moved into
// place by commit(); destroyed uncommitted, it removes the temporary folder, so a failed
// or interrupted run leaves nothing behind and a previous output stays as it was.
class StagedDir {
 public:
  // Checks `out_dir` before any work: it must be absent, an empty folder, or a previous
  // output (a folder holding `marker`). InvalidInput naming `subject` otherwise.
  // commit() into a previous output replaces only the entries this run wrote (the others
  // stay); with `clean` it replaces the whole folder.
  StagedDir(const fs::path& out_dir, const std::string& subject, const std::string& marker = "summary.json",
            bool clean = false);
  ~StagedDir();
  StagedDir(const StagedDir&) = delete;
  StagedDir& operator=(const StagedDir&) = delete;
  // Creates the temporary folder (once) and returns it: everything is written in there.
  const fs::path& create();
  const fs::path& finalPath() const { return out_dir_; }
  // True when the final folder holds a previous output that commit() merges into.
  bool mergesIntoPrevious() const { return replace_ && !clean_; }
  // Moves the temporary folder's entries into place (under commitLock()).
  void commit();

 private:
  fs::path out_dir_, tmp_;
  bool replace_ = false, clean_ = false, committed_ = false;
};

// An input of a command, by the flag that named it.
struct NamedPath {
  fs::path path;
  std::string flag;
};

// Refuses (InvalidInput naming `output_flag`) an output path that is one of `inputs` (the
// same file after resolving links: same device and inode) or an existing folder that holds
// one of them (at any depth), so no command can overwrite or delete what it reads.
void checkOutputSparesInputs(const fs::path& output, const std::string& output_flag,
                             const std::vector<NamedPath>& inputs);

}  // namespace retex
