#pragma once
// The on-disk state of a batch run under <out>/: one folder per job (jobs/<name>/) holding
// the job's outputs, log.txt, summary.json, thumb.png and the markers: done.json (atomic,
// written last, holding the hash of the command, options and input files' contents) or
// failed.json; job.lock while a process runs the job. Everything a rerun, another shard or
// the report needs is read back from these files.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace retex::batch {

namespace fs = std::filesystem;

// SHA-256 (FIPS 180-4), for content hashes.
class Sha256 {
 public:
  Sha256();
  void update(const void* data, std::size_t size);
  void update(const std::string& s) { update(s.data(), s.size()); }
  std::string hexDigest();  // finishes; the object is then spent

 private:
  void block(const std::uint8_t* p);
  std::uint32_t h_[8];
  std::uint8_t buf_[64];
  std::size_t used_ = 0;
  std::uint64_t bits_ = 0;
};

// Paths of one job's folder.
struct JobPaths {
  fs::path dir;      // <out>/jobs/<name>
  fs::path log;      // log.txt: the command's stderr (and stdout when not JSON)
  fs::path stdout_;  // .stdout.json while running: the command's --json output
  fs::path summary;  // summary.json: the batch's record of the job (with the command's summary)
  fs::path done;     // done.json: the done marker
  fs::path failed;   // failed.json: the failure marker
  fs::path lock;     // job.lock: held while a process runs the job
  fs::path thumb;    // thumb.png: thumbnail of the main render
};
JobPaths jobPaths(const fs::path& out_dir, const std::string& name);

// Hash of a job: the command, its options (as argv words, outputs and device left out) and
// the contents of every input (a folder: its files' relative paths and contents, recursively,
// in sorted order; temporaries and job.lock left out). Throws InvalidInput naming a missing input.
std::string hashJob(const std::string& command, const std::vector<std::string>& hashed_argv,
                    const std::vector<std::string>& inputs);

// A marker file's JSON, or nullopt when absent or unreadable (a torn marker cannot exist: they
// are written atomically, but a file edited by hand is treated as absent).
std::optional<nlohmann::json> readMarker(const fs::path& path);

// An exclusive per-job lock: job.lock created with O_EXCL holding {"host", "pid"}. A lock left
// by a process that no longer runs on this host is stale and taken over; a lock of another
// host is respected (it may still run there).
class JobLock {
 public:
  // The lock, or nullopt when a live process (here or on another host) holds it.
  static std::optional<JobLock> acquire(const fs::path& lock_file);
  // The holder of an existing lock ("host:pid"), "" when none; `alive` tells whether it runs.
  static std::string holder(const fs::path& lock_file, bool* alive = nullptr);
  JobLock(JobLock&& o) noexcept : path_(std::move(o.path_)) { o.path_.clear(); }
  JobLock& operator=(JobLock&&) = delete;
  ~JobLock();
  void release();
  // Records a child process (an --isolate job) in the lock: the lock stays live while either
  // runs, so a child orphaned by a killed worker keeps its job from being started twice.
  void addChild(long pid);

 private:
  explicit JobLock(fs::path p) : path_(std::move(p)) {}
  fs::path path_;
};

// This host's name (gethostname).
std::string hostName();

// The last `max_bytes` of a text file (at a line start when possible), "" when absent.
std::string fileTail(const fs::path& path, std::size_t max_bytes = 2000);

}  // namespace retex::batch
