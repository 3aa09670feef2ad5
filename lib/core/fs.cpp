#include "core/fs.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <set>

#include <sys/stat.h>
#include <unistd.h>

#include "core/error.h"
#include "core/interrupt.h"

namespace retex {

namespace {

std::atomic<unsigned> g_counter{0};

// Longest file name component (NAME_MAX on Linux file systems).
constexpr size_t kNameMax = 255;
// Longest temporary suffix: ".old-" / ".tmp-" + pid (10) + "-" + counter (10), plus the leading '.'.
constexpr size_t kSuffixMax = 1 + 5 + 10 + 1 + 10;

// A temporary's name -> the pid that made it and the name it stands for (empty when
// the name is not one of ours). Forms: ".<name>.<tag>-<pid>" and ".<name>.<tag>-<pid>-<n>".
struct TempName {
  long pid = -1;
  std::string tag, original;
};
TempName parseTempName(const std::string& n) {
  TempName out;
  if (n.size() < 8 || n[0] != '.') return out;
  for (const char* tag : {".tmp-", ".old-"}) {
    const size_t at = n.rfind(tag);
    if (at == std::string::npos || at < 2) continue;
    const std::string rest = n.substr(at + 5);
    const size_t dash = rest.find('-');
    const std::string pid = rest.substr(0, dash);
    const std::string counter = dash == std::string::npos ? "" : rest.substr(dash + 1);
    auto digits = [](const std::string& d) {
      return !d.empty() && d.size() <= 10 && d.find_first_not_of("0123456789") == std::string::npos;
    };
    if (!digits(pid) || (dash != std::string::npos && !digits(counter))) continue;
    out.pid = std::stol(pid);
    out.tag = std::string(tag).substr(1, 3);
    out.original = n.substr(1, at - 1);
    return out;
  }
  return out;
}

std::uint64_t fnv1a64(std::string_view s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

bool processGone(long pid) {
  if (pid <= 0 || pid == long(::getpid())) return false;
  return ::kill(pid_t(pid), 0) != 0 && errno == ESRCH;
}

}  // namespace

fs::path temporarySibling(const fs::path& target, std::string_view tag, long counter) {
  std::string name = target.filename().string();
  if (name.size() + kSuffixMax > kNameMax) {
    size_t keep = kNameMax - kSuffixMax - 18;
    // Cut on a UTF-8 character boundary.
    while (keep > 0 && (static_cast<unsigned char>(name[keep]) & 0xC0) == 0x80) --keep;
    name = fmt::format("{}~{:016x}", name.substr(0, keep), fnv1a64(name));
  }
  std::string t = counter >= 0 ? fmt::format(".{}.{}-{}-{}", name, tag, ::getpid(), counter)
                               : fmt::format(".{}.{}-{}", name, tag, ::getpid());
  fs::path dir = target.parent_path();
  return dir.empty() ? fs::path(t) : dir / t;
}

void removeStaleTemporaries(const fs::path& dir_in) {
  static std::mutex mutex;
  static std::set<fs::path> swept;
  const fs::path dir = dir_in.empty() ? fs::path(".") : dir_in;
  {
    std::lock_guard<std::mutex> g(mutex);
    if (!swept.insert(dir.lexically_normal()).second) return;
  }
  std::error_code ec;
  fs::directory_iterator it(dir, ec), end;
  std::vector<fs::path> entries;
  for (; !ec && it != end; it.increment(ec)) entries.push_back(it->path());
  for (const fs::path& p : entries) {
    const TempName t = parseTempName(p.filename().string());
    if (t.pid < 0 || !processGone(t.pid)) continue;
    std::error_code e2;
    const fs::path original = dir / t.original;
    if (t.tag == "old" && t.original.find('~') == std::string::npos && !fs::exists(fs::symlink_status(original, e2))) {
      fs::rename(p, original, e2);
      if (!e2) continue;
    }
    fs::remove_all(p, e2);
  }
}

AtomicFile::AtomicFile(fs::path target) : target_(std::move(target)) {
  checkInterrupt();
  fs::path dir = target_.parent_path();
  if (!dir.empty()) ensureDirectory(dir);
  removeStaleTemporaries(dir);
  temp_ = temporarySibling(target_, "tmp", long(g_counter.fetch_add(1)));
  registerTemporary(temp_);
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temp_, ec);
  }
  unregisterTemporary(temp_);
}

void AtomicFile::commit() {
  // Test hook: RETEX_TEST_STOP_AT=atomic.commit:KILL dies with the temporary written, not renamed.
  testKillPoint("atomic.commit");
  auto lock = commitLock();
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec) throw Error(fmt::format("cannot move output into place: {}", ec.message()), target_.string());
  committed_ = true;
  unregisterTemporary(temp_);
}

void writeFileAtomic(const fs::path& path, std::string_view bytes) {
  AtomicFile file(path);
  {
    std::FILE* f = std::fopen(file.tempPath().c_str(), "wb");
    if (!f) throw Error(fmt::format("cannot write file: {}", std::strerror(errno)), path.string());
    size_t n = bytes.empty() ? 0 : std::fwrite(bytes.data(), 1, bytes.size(), f);
    bool ok = n == bytes.size() && std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
    int err = errno;
    ok = (std::fclose(f) == 0) && ok;
    if (!ok) throw Error(fmt::format("cannot write file: {}", std::strerror(err)), path.string());
  }
  file.commit();
}

void writeFileAtomic(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  writeFileAtomic(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

std::string readFile(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InvalidInput("file does not exist", path.string());
  if (fs::is_directory(path, ec)) throw InvalidInput("expected a file, got a directory", path.string());
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidInput(fmt::format("cannot open file: {}", std::strerror(errno)), path.string());
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InvalidInput("error while reading file", path.string());
  return data;
}

void ensureDirectory(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(fmt::format("cannot create directory: {}", ec.message()), dir.string());
}

// ---- StagedDir ----

namespace {

fs::path normalizedDir(const fs::path& p) {
  fs::path n = p.lexically_normal();
  if (n.filename().empty()) n = n.parent_path();
  return n;
}

fs::path withDotDir(fs::path p) {
  if (p.parent_path().empty()) p = fs::path(".") / p;
  return p;
}

// Renames `from` onto `to`, naming `to` on failure.
void renameOrThrow(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::rename(from, to, ec);
  if (ec) throw Error(fmt::format("cannot move output into place: {}", ec.message()), to.string());
}

}  // namespace

StagedDir::StagedDir(const fs::path& out_dir, const std::string& subject, const std::string& marker, bool clean)
    : out_dir_(normalizedDir(out_dir)), clean_(clean) {
  RETEX_CHECK_INPUT(!out_dir_.empty(), subject, "an output folder is required");
  removeStaleTemporaries(withDotDir(out_dir_).parent_path());
  std::error_code ec;
  if (fs::exists(out_dir_, ec)) {
    RETEX_CHECK_INPUT(fs::is_directory(out_dir_, ec), subject, "'{}' exists and is not a folder", out_dir_.string());
    removeStaleTemporaries(out_dir_);
    const bool empty = fs::is_empty(out_dir_, ec);
    RETEX_CHECK_INPUT(empty || fs::exists(out_dir_ / marker, ec), subject,
                      "'{}' exists, is not empty and is not a previous output (no {})", out_dir_.string(), marker);
    replace_ = !empty;
  }
}

StagedDir::~StagedDir() {
  if (tmp_.empty()) return;
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
  unregisterTemporary(tmp_);
}

const fs::path& StagedDir::create() {
  if (!tmp_.empty()) return tmp_;
  tmp_ = withDotDir(temporarySibling(out_dir_, "tmp"));
  registerTemporary(tmp_);
  std::error_code ec;
  fs::remove_all(tmp_, ec);
  ensureDirectory(tmp_);
  return tmp_;
}

void StagedDir::commit() {
  create();
  auto lock = commitLock();
  checkInterrupt();
  std::error_code ec;
  if (replace_ && !clean_ && fs::exists(out_dir_, ec)) {
    // Merge: each entry this run wrote replaces its namesake; the rest stays.
    std::vector<fs::path> entries;
    for (const auto& e : fs::directory_iterator(tmp_)) entries.push_back(e.path().filename());
    std::sort(entries.begin(), entries.end());
    for (const fs::path& name : entries) {
      const fs::path dst = out_dir_ / name;
      fs::path old;
      if (fs::exists(fs::symlink_status(dst, ec))) {
        old = temporarySibling(dst, "old");
        registerTemporary(old);
        fs::remove_all(old, ec);
        renameOrThrow(dst, old);
        testKillPoint("staged.commit");
      }
      renameOrThrow(tmp_ / name, dst);
      if (!old.empty()) {
        fs::remove_all(old, ec);
        unregisterTemporary(old);
      }
    }
    fs::remove_all(tmp_, ec);
  } else {
    fs::path old;
    if (replace_ && fs::exists(out_dir_, ec)) {
      old = withDotDir(temporarySibling(out_dir_, "old"));
      registerTemporary(old);
      fs::remove_all(old, ec);
      renameOrThrow(out_dir_, old);
    } else if (fs::exists(out_dir_, ec)) {
      fs::remove(out_dir_, ec);  // an empty folder
    }
    renameOrThrow(tmp_, out_dir_);
    if (!old.empty()) {
      fs::remove_all(old, ec);
      unregisterTemporary(old);
    }
  }
  committed_ = true;
}

// ---- inputs kept ----

void checkOutputSparesInputs(const fs::path& output, const std::string& output_flag,
                             const std::vector<NamedPath>& inputs) {
  if (output.empty()) return;
  struct stat out_st {};
  if (::stat(output.c_str(), &out_st) != 0) return;  // absent: it is none of the inputs and holds none
  const bool out_is_dir = S_ISDIR(out_st.st_mode);
  for (const NamedPath& in : inputs) {
    if (in.path.empty()) continue;
    std::error_code ec;
    fs::path p = fs::canonical(in.path, ec);
    if (ec) continue;  // an input that does not exist is reported by its reader
    for (bool first = true;; first = false) {
      struct stat st {};
      if (::stat(p.c_str(), &st) == 0 && st.st_dev == out_st.st_dev && st.st_ino == out_st.st_ino) {
        if (first)
          throw InvalidInput(fmt::format("the output '{}' is the input {} '{}': it would be overwritten; "
                                         "choose another output",
                                         output.string(), in.flag, in.path.string()),
                             output_flag);
        throw InvalidInput(fmt::format("the output folder '{}' holds the input {} '{}': writing the folder could "
                                       "overwrite or delete it; choose another folder",
                                       output.string(), in.flag, in.path.string()),
                           output_flag);
      }
      if (!out_is_dir || p == p.root_path() || p.parent_path() == p) break;
      p = p.parent_path();
    }
  }
}

}  // namespace retex
