#pragma once
// Running the jobs of a manifest: one job, idempotently (executeJob), and whole runs on one
// machine (runLocal: long-lived worker processes fed by a coordinator), as one shard of a
// job array (runShard) and across MPI ranks (runMpi, batch/mpi.h). docs/batch.md.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace retex::batch {

namespace fs = std::filesystem;

// One job as the runner needs it: resolved by the caller (apps/retex) from a JobSpec.
struct Job {
  std::size_t index = 0;               // position in the manifest
  std::string name;                    // folder name under <out>/jobs/
  std::string command;                 // "synth", "retexture image", ...
  std::vector<std::string> argv;       // the command words and every option, outputs and --json included
  std::vector<std::string> hash_argv;  // the options that define the result (no outputs, --device, --quiet)
  std::vector<std::string> inputs;     // absolute paths of input files and folders (hashed by content)
  std::vector<std::string> outputs;    // absolute paths the job writes (removed before it runs)
  std::string render;                  // the main render to thumbnail ("" = none)
  std::vector<std::size_t> deps;       // jobs whose outputs this one reads (run first)
  nlohmann::json toJson() const;
  static Job fromJson(const nlohmann::json& j);
};

// How jobs are run.
struct RunSettings {
  fs::path out_dir;           // the run's output folder (absolute)
  bool isolate = false;       // run each job as a fresh `retex` process instead of in the worker
  double timeout_s = 0;       // wall-clock limit per job in seconds (0 = none)
  bool retry_failed = false;  // rerun jobs whose failure marker matches their hash
  fs::path exe;               // the retex binary (for --isolate children and local workers)
  std::string device;         // --device given to jobs that name none ("" = RETEX_DEVICE / auto)
  bool quiet = false;         // no progress line
  void check() const;         // throws InvalidArgument naming the field
  nlohmann::json toJson() const;
  static RunSettings fromJson(const nlohmann::json& j);
};

// What became of one job.
struct Outcome {
  std::size_t index = 0;
  std::string name;
  std::string status;       // done | skipped (done before, unchanged) | failed | blocked | locked | interrupted
  bool kept_failure = false;  // status failed from a previous run's marker (not rerun: no --retry-failed)
  int exit_code = 0;        // the command's exit status (0 done, 1 runtime failure, 2 bad input)
  int signal = 0;           // the signal that ended it (crash, kill, timeout), 0 = none
  std::string reason;       // failed: "exit", "signal", "timeout", "worker" (its worker process died)
  double ms = 0;            // wall time of the job
  std::string stderr_tail;  // failed: the end of its log
  nlohmann::json toJson() const;
  static Outcome fromJson(const nlohmann::json& j);
};

// Runs one job's argv (e.g. {"synth", "--exemplar", ...}) in this process through the CLI,
// returning its exit status; stdout and stderr are already redirected to the job's files.
using InProcessRunner = std::function<int(const std::vector<std::string>& argv)>;

// What the worker process reports about itself in every job's summary.json ("worker": e.g. its
// pid and how many OpenCL contexts it has created); set once per process by the app.
void setWorkerInfo(std::function<nlohmann::json()> info);

// Runs `job` unless its done marker holds its current hash (skipped), or its failure marker
// does and retry_failed is off. Takes the job's lock (status locked when a live process
// holds it), removes a previous attempt's outputs, markers and temporaries first, and writes
// log.txt, summary.json, thumb.png and done.json (last) or failed.json.
Outcome executeJob(const Job& job, const RunSettings& settings, const InProcessRunner& run);

// Writes the failure marker and summary of a job whose worker process could not (it died or
// was killed for the timeout); removes the dead worker's lock.
void recordFailure(const Job& job, const RunSettings& settings, const Outcome& outcome);

// Dependency-aware dispatch: a job is ready when every job it depends on is done or skipped;
// one whose dependency failed is blocked.
class Scheduler {
 public:
  explicit Scheduler(const std::vector<Job>& jobs);
  // The next ready job (manifest order), marked dispatched; nullopt when none is ready now.
  std::optional<std::size_t> next();
  // Records a finished job; returns the outcomes of jobs blocked by it (status blocked).
  std::vector<Outcome> finish(const Outcome& o);
  // Puts a dispatched job back (its worker was lost before starting it).
  void requeue(std::size_t index);
  bool allFinished() const { return finished_ == jobs_.size(); }
  std::size_t remaining() const { return jobs_.size() - finished_; }

 private:
  const std::vector<Job>& jobs_;
  std::vector<int> state_;  // 0 waiting, 1 dispatched, 2 ok, 3 failed
  std::vector<std::vector<std::size_t>> dependents_;
  std::vector<std::size_t> unfinished_deps_;  // per job: dependencies not yet ok
  std::set<std::size_t> ready_;               // waiting jobs whose dependencies are all ok
  std::size_t finished_ = 0;
};

// Counts of a run and the progress line "batch: 12 done (3 skipped), 1 failed, 37 remaining,
// 4.2 jobs/min, ETA 8m50s" on stderr (unless quiet).
struct RunStats {
  std::size_t total = 0, done = 0, skipped = 0, failed = 0, blocked = 0, locked = 0, interrupted = 0;
  double elapsed_ms = 0;
  std::vector<Outcome> outcomes;
  void add(const Outcome& o);
  std::size_t remaining() const { return total - done - failed - blocked - locked - interrupted; }
  std::size_t ran() const;       // jobs run in this run (done or failed here, not skipped or kept)
  double jobsPerMinute() const;  // jobs run (not skipped) per minute of the run
  std::string line() const;
  nlohmann::json toJson() const;
};

// A run on this machine: `workers` long-lived `retex batch-worker` processes (each keeps its
// OpenCL context across jobs), fed one job at a time; worker i uses devices[i % size] when
// given. A worker that dies (crash, out of memory) or exceeds the timeout (killed) has its
// job recorded as failed and is replaced; the run goes on.
RunStats runLocal(const std::vector<Job>& jobs, const RunSettings& settings, int workers,
                  const std::vector<std::string>& devices);
// The worker side of runLocal: reads settings then jobs (JSON lines) from in_fd, answers
// outcomes on out_fd; ends at end of input.
int workerLoop(int in_fd, int out_fd, const InProcessRunner& run);
// Shard `shard` of `count` (jobs with index % count == shard) in this process, the jobs they
// depend on first (taken by whichever shard gets there: per-job locks).
RunStats runShard(const std::vector<Job>& jobs, const RunSettings& settings, int shard, int count,
                  const InProcessRunner& run);
// Writes <out>/report.json and report.html from the markers on disk (so shards merge), and
// returns the report.
nlohmann::json writeReport(const std::vector<Job>& jobs, const fs::path& out_dir, const nlohmann::json& run_info);

}  // namespace retex::batch
