// retex batch MANIFEST -o OUT: runs a manifest's jobs (docs/batch.md), resumably, on local
// worker processes, as a shard of a job array (--shard, SLURM_ARRAY_*), or across MPI ranks
// (mpirun / srun). The whole manifest is checked before anything runs. The reusable parts
// (manifest, markers, locks, scheduling, report, MPI) are lib/batch; this file turns
// manifest jobs into command lines through the table of batch_jobs.cpp.
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <map>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "batch/manifest.h"
#include "batch/mpi.h"
#include "batch/run.h"
#include "batch/store.h"
#include "batch_jobs.h"
#include "cli_common.h"
#include "commands.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/interrupt.h"
#include "core/log.h"

namespace retex::app {

namespace {

using json = nlohmann::json;

struct BatchFlags {
  CommonFlags common;         // --device --seed --quiet --json
  std::string manifest;       // MANIFEST: the manifest file
  std::string output;         // -o: the run's output folder
  int workers = 1;            // --workers: local worker processes
  bool isolate = false;       // --isolate: a fresh retex process per job
  double timeout = 0;         // --timeout: seconds per job (0 = none)
  bool retry_failed = false;  // --retry-failed: rerun jobs that failed before
  std::string shard;          // --shard i/n (or SLURM_ARRAY_TASK_ID / _COUNT)
  std::string device_map;     // --device-map: comma list of devices by local rank / worker
  bool dry_run = false;       // --dry-run: check and list the jobs, run nothing
  bool seed_given = false;    // whether --seed was given (then jobs without their own --seed get it)
};

fs::path selfExe() {
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path("retex") : p;
}

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  for (size_t start = 0; start <= s.size() && !s.empty();) {
    const size_t c = std::min(s.find(',', start), s.size());
    out.push_back(s.substr(start, c - start));
    start = c + 1;
  }
  return out;
}

std::string valueText(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

// Turns the manifest's jobs into runnable jobs, checking everything a job needs before any
// runs: the command, every option (through the command's own parser), input files, outputs.
std::vector<batch::Job> resolveJobs(const batch::Manifest& m, const fs::path& out_dir, const BatchFlags& flags) {
  std::vector<batch::Job> jobs;
  std::map<std::string, std::size_t> by_name;
  const std::string file = m.file.string();
  for (std::size_t i = 0; i < m.jobs.size(); ++i) {
    const batch::JobSpec& spec = m.jobs[i];
    const std::string who = fmt::format("job '{}'", spec.name);
    auto fail = [&](const std::string& field, const std::string& message) {
      throw InvalidInput(fmt::format("{}: {}", who, message), fmt::format("{} {}{}", file, spec.where, field));
    };
    const BatchCommand* cmd = findBatchCommand(spec.command);
    if (!cmd) {
      std::string known;
      for (const auto& c : batchCommands()) known += (known.empty() ? "" : ", ") + c.name;
      fail(".command", fmt::format("unknown command '{}' (retex batch runs: {})", sanitized(spec.command, 60), known));
    }
    batch::Job job;
    job.index = i;
    job.name = spec.name;
    job.command = cmd->name;
    const batch::JobPaths paths = batch::jobPaths(out_dir, spec.name);
    std::vector<std::string> opts, hashed;
    bool has_seed = false;
    for (const auto& o : spec.options) {
      const std::string field = ".options." + o.flag;
      if (o.flag == "--json" || o.flag == "--quiet" || o.flag == "--help" || o.flag == "-h")
        fail(field, fmt::format("{} is set by retex batch, not by a job", o.flag));
      const auto out = std::find_if(cmd->outputs.begin(), cmd->outputs.end(), [&](const BatchOutput& b) {
        return b.flag == o.flag || (b.flag == "-o" && o.flag == "--output");
      });
      if (out != cmd->outputs.end()) {
        if (out->always || !(o.value.is_boolean()))
          fail(field, fmt::format("{} is an output: retex batch places it in the job's folder{}", o.flag,
                                  out->always ? "" : " (give true to ask for it)"));
        if (o.value.get<bool>()) {
          const std::string path = (paths.dir / out->path).string();
          opts.insert(opts.end(), {o.flag, path});
          job.outputs.push_back(path);
        }
        continue;
      }
      if (o.flag == "--seed") has_seed = true;
      const bool is_input = std::find(cmd->inputs.begin(), cmd->inputs.end(), o.flag) != cmd->inputs.end();
      // "K:path" inputs (retexture video's --mask-key): the part after the first ':' is the file.
      const bool is_keyed = std::find(cmd->inputs.begin(), cmd->inputs.end(), o.flag + ":") != cmd->inputs.end();
      std::vector<std::string> values;
      if (o.value.is_boolean()) {
        if (!o.value.get<bool>()) continue;
      } else {
        for (const auto& v : o.value.is_array() ? o.value : json::array({o.value})) {
          std::string text = valueText(v);
          if (is_keyed) {
            const size_t colon = v.is_string() ? text.find(':') : std::string::npos;
            if (colon == std::string::npos) fail(field, fmt::format("{} takes K:file, got {}", o.flag, sanitized(text, 100)));
            const std::string file = text.substr(colon + 1);
            const fs::path p = fs::path(file).is_absolute() ? fs::path(file) : m.base_dir / file;
            std::error_code ec;
            if (!fs::exists(p, ec)) fail(field, fmt::format("{}: no such file '{}'", o.flag, sanitized(file, 200)));
            text = text.substr(0, colon + 1) + fs::absolute(p).lexically_normal().string();
            job.inputs.push_back(fs::absolute(p).lexically_normal().string());
          } else if (is_input) {
            if (!v.is_string()) fail(field, fmt::format("{} takes a file, got {}", o.flag, text));
            if (!text.empty() && text[0] == '@') {
              const std::string ref = text.substr(1);
              const auto it = by_name.find(ref);
              if (it == by_name.end())
                fail(field, fmt::format("{} '{}' names no earlier job (a job's output is '@<name of an earlier job>')",
                                        o.flag, sanitized(text, 100)));
              text = jobs[it->second].outputs.front();
              job.deps.push_back(it->second);
            } else {
              const fs::path p = fs::path(text).is_absolute() ? fs::path(text) : m.base_dir / text;
              std::error_code ec;
              if (!fs::exists(p, ec)) fail(field, fmt::format("{}: no such file '{}'", o.flag, sanitized(text, 200)));
              text = fs::absolute(p).lexically_normal().string();
            }
            job.inputs.push_back(text);
          }
          values.push_back(text);
        }
      }
      opts.push_back(o.flag);
      opts.insert(opts.end(), values.begin(), values.end());
      if (o.flag != "--device") {
        hashed.push_back(o.flag);
        hashed.insert(hashed.end(), values.begin(), values.end());
      }
    }
    if (!has_seed && flags.seed_given) {
      opts.insert(opts.end(), {"--seed", std::to_string(flags.common.seed)});
      hashed.insert(hashed.end(), {"--seed", std::to_string(flags.common.seed)});
    }
    // The main output, always in the job's folder.
    const std::string main_out = (paths.dir / cmd->outputs.front().path).string();
    opts.insert(opts.end(), {cmd->outputs.front().flag, main_out});
    job.outputs.insert(job.outputs.begin(), main_out);
    std::vector<std::string> argv;
    for (size_t s = 0, e; s < cmd->name.size(); s = e + 1) {
      e = std::min(cmd->name.find(' ', s), cmd->name.size());
      argv.push_back(cmd->name.substr(s, e - s));
    }
    argv.insert(argv.end(), opts.begin(), opts.end());
    argv.push_back("--json");
    if (const std::string err = checkCommandOptions(*cmd, argv); !err.empty())
      fail(".options", fmt::format("{}", sanitized(err, 300)));
    job.argv = argv;
    job.hash_argv = hashed;
    // The main render.
    std::string render = cmd->render;
    if (const size_t open = render.find("{"); open != std::string::npos) {
      const size_t close = render.find('}', open);
      const std::string key = render.substr(open + 1, close - open - 1);
      const std::string flag = key.substr(0, key.find('.'));
      std::string stem;
      const auto it = std::find(argv.begin(), argv.end(), flag);
      if (it != argv.end() && it + 1 != argv.end()) stem = fs::path(*(it + 1)).stem().string();
      render.replace(open, close - open + 1, stem);
    }
    job.render = render.empty() ? main_out : (fs::path(main_out) / render).string();
    by_name[job.name] = i;
    jobs.push_back(std::move(job));
  }
  return jobs;
}

}  // namespace

namespace {

// --shard i/n, else SLURM_ARRAY_TASK_ID (- SLURM_ARRAY_TASK_MIN) of SLURM_ARRAY_TASK_COUNT.
bool shardOf(const std::string& text, int* shard, int* count) {
  std::string spec = text;
  std::string subject = "--shard";
  if (spec.empty() || spec == "slurm") {
    const char* id = std::getenv("SLURM_ARRAY_TASK_ID");
    const char* n = std::getenv("SLURM_ARRAY_TASK_COUNT");
    if (!id) {
      RETEX_CHECK_INPUT(spec.empty(), "--shard", "--shard slurm needs SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT");
      return false;
    }
    RETEX_CHECK_INPUT(n != nullptr, "SLURM_ARRAY_TASK_COUNT", "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not");
    const char* min = std::getenv("SLURM_ARRAY_TASK_MIN");
    try {
      *shard = std::stoi(id) - (min ? std::stoi(min) : 0);
      *count = std::stoi(n);
    } catch (const std::exception&) {
      throw InvalidInput(fmt::format("SLURM_ARRAY_TASK_ID '{}' / SLURM_ARRAY_TASK_COUNT '{}' must be integers", id, n),
                         "SLURM_ARRAY_TASK_ID");
    }
    subject = "SLURM_ARRAY_TASK_ID";
  } else {
    const size_t slash = spec.find('/');
    RETEX_CHECK_INPUT(slash != std::string::npos, "--shard", "shard must be i/n (0-based i), got '{}'", sanitized(spec, 40));
    try {
      size_t a = 0, b = 0;
      *shard = std::stoi(spec.substr(0, slash), &a);
      *count = std::stoi(spec.substr(slash + 1), &b);
      RETEX_CHECK_INPUT(a == slash && b == spec.size() - slash - 1, "--shard", "shard must be i/n, got '{}'", sanitized(spec, 40));
    } catch (const std::logic_error&) {
      throw InvalidInput(fmt::format("shard must be i/n with integers, got '{}'", sanitized(spec, 40)), "--shard");
    }
  }
  RETEX_CHECK_INPUT(*count >= 1 && *shard >= 0 && *shard < *count, subject,
                    "shard {} of {}: needs 0 <= i < n", *shard, *count);
  return true;
}

int mpiWorldSize() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "SLURM_NTASKS"})
    if (const char* s = std::getenv(v)) return std::atoi(s);
  return 1;
}

// The worker's own record in every job summary: the long-lived process and its contexts.
void reportWorker(const std::string& mode) {
  auto jobs = std::make_shared<long>(0);
  batch::setWorkerInfo([mode, jobs] {
    return json{{"mode", mode}, {"pid", long(::getpid())}, {"jobs_in_process", ++*jobs},
                {"opencl_contexts_created", contextsCreated()}};
  });
}

void runBatch(BatchFlags& flags) {
  applyCommonFlags(flags.common);
  RETEX_CHECK_INPUT(!flags.output.empty(), "-o", "an output folder is required");
  RETEX_CHECK_INPUT(flags.timeout >= 0, "--timeout", "the timeout must be >= 0 seconds, got {}", flags.timeout);
  RETEX_CHECK_INPUT(flags.workers >= 1 && flags.workers <= 1024, "--workers", "workers must be in 1..1024, got {}",
                    flags.workers);
  const std::vector<std::string> devices = splitList(flags.device_map);
  for (const auto& d : devices) RETEX_CHECK_INPUT(!d.empty(), "--device-map", "an empty device in '{}'", flags.device_map);
  int shard = 0, shards = 1;
  const bool under_mpi = batch::launchedUnderMpi() && mpiWorldSize() > 1;
  // Under MPI the SLURM_ARRAY_* variables do not make shards (only an explicit --shard).
  const bool sharded = (flags.shard.empty() && under_mpi) ? false : shardOf(flags.shard, &shard, &shards);
  const bool mpi = !sharded && under_mpi;
  RETEX_CHECK_INPUT(!(mpi || sharded) || flags.timeout == 0 || flags.isolate, "--timeout",
                    "--timeout under MPI or --shard needs --isolate (a job inside the rank's own process cannot be stopped)");
  RETEX_CHECK_INPUT(!sharded || flags.workers == 1, "--workers", "--workers applies only to a local run (not --shard)");
  RETEX_CHECK_INPUT(!mpi || batch::mpiBuilt(), "mpirun", "this retex was built without MPI");
  const fs::path out_dir = fs::absolute(flags.output).lexically_normal();
  const batch::Manifest manifest = batch::readManifest(flags.manifest);
  {
    std::error_code ec;
    RETEX_CHECK_INPUT(!fs::exists(out_dir, ec) || fs::is_directory(out_dir, ec), "-o", "'{}' is a file, not a folder",
                      flags.output);
  }
  const std::vector<batch::Job> jobs = resolveJobs(manifest, out_dir, flags);
  // No manifest input may live inside the output folder (a rerun would remove it); the
  // outputs of earlier jobs ("@name") do, by design.
  {
    const std::string jobs_dir = (out_dir / "jobs").string() + "/";
    std::vector<NamedPath> inputs;
    for (const auto& j : jobs)
      for (const auto& in : j.inputs)
        if (in.rfind(jobs_dir, 0) != 0) inputs.push_back({in, fmt::format("job '{}' input", j.name)});
    checkOutputSparesInputs(out_dir, "-o", inputs);
  }
  const std::string mode = sharded ? "shard" : mpi ? "mpi" : "local";
  if (flags.dry_run) {
    if (flags.common.json) {
      json list = json::array();
      for (const auto& j : jobs) list.push_back({{"name", j.name}, {"command", j.command}, {"argv", j.argv}});
      std::cout << json{{"command", "batch"}, {"dry_run", true}, {"mode", mode}, {"jobs", jobs.size()}, {"job_list", list}}
                       .dump(2, ' ', false, json::error_handler_t::replace)
                << "\n";
    } else {
      for (const auto& j : jobs) {
        std::string line = "retex";
        for (const auto& a : j.argv) line += " " + a;
        fmt::print("{}: {}\n", j.name, line);
      }
      fmt::print("retex batch: {} jobs, all checked (dry run: nothing ran)\n", jobs.size());
    }
    return;
  }
  ensureDirectory(out_dir / "jobs");
  batch::RunSettings s;
  s.out_dir = out_dir;
  s.isolate = flags.isolate;
  s.timeout_s = flags.timeout;
  s.retry_failed = flags.retry_failed;
  s.exe = selfExe();
  s.device = flags.common.device;
  s.quiet = flags.common.quiet;
  batch::RunStats st;
  int workers = flags.workers;
  bool root = true;
  if (sharded) {
    keepContextsAcrossCommands(true);
    reportWorker("shard");
    st = batch::runShard(jobs, s, shard, shards, runCommandInProcess);
    workers = 1;
  } else if (mpi) {
    keepContextsAcrossCommands(true);
    reportWorker("mpi");
    st = batch::runMpi(jobs, s, devices, runCommandInProcess, &root);
    workers = mpiWorldSize() - 1;
  } else {
    st = batch::runLocal(jobs, s, flags.workers, devices);
  }
  if (!root) return;
  json info{{"mode", mode}, {"workers", workers}, {"isolate", flags.isolate}, {"manifest", fs::absolute(flags.manifest).string()}};
  if (sharded) info["shard"] = fmt::format("{}/{}", shard, shards);
  info["stats"] = st.toJson();
  batch::writeReport(jobs, out_dir, info);
  json j = st.toJson();
  j["command"] = "batch";
  j["mode"] = mode;
  j["workers"] = workers;
  j["isolate"] = flags.isolate;
  j["output"] = out_dir.string();
  j["report"] = (out_dir / "report.html").string();
  if (sharded) j["shard"] = fmt::format("{}/{}", shard, shards);
  json failed = json::array();
  for (const auto& o : st.outcomes)
    if (o.status == "failed" || o.status == "blocked")
      failed.push_back({{"name", o.name}, {"status", o.status}, {"reason", o.reason}, {"exit_code", o.exit_code},
                        {"signal", o.signal}});
  j["failed_jobs"] = failed;
  if (flags.common.json)
    std::cout << j.dump(2, ' ', false, json::error_handler_t::replace) << "\n";
  else
    fmt::print("retex batch: {} jobs: {} done ({} skipped), {} failed, {} blocked; report {}\n", st.total, st.done,
               st.skipped, st.failed, st.blocked, (out_dir / "report.html").string());
  if (st.failed + st.blocked > 0)
    throw Error(fmt::format("{} of {} jobs failed or were blocked (see {})", st.failed + st.blocked, st.total,
                            (out_dir / "report.html").string()),
                "batch");
}

}  // namespace


void addBatchCommand(CLI::App& app) {
  auto flags = std::make_shared<BatchFlags>();
  CLI::App* cmd =
      app.add_subcommand("batch", "Run a manifest of jobs (resumable; local workers, --shard job arrays, MPI ranks)")
          ->footer(
              "Examples:\n"
              "  retex batch docs/examples/batch_sample.json -o runs/sample/\n"
              "  retex batch collection.json -o runs/c/ --workers 2 --isolate --timeout 600\n"
              "  mpirun -np 5 retex batch collection.json -o runs/c/ --device-map gpu,cpu\n"
              "  sbatch --array=0-31 --wrap 'retex batch collection.json -o runs/c/ --shard slurm'\n"
              "See docs/batch.md for the manifest format.");
  addCommonFlags(cmd, flags->common);
  cmd->add_option("manifest", flags->manifest, "The manifest (JSON, docs/batch.md)")->required();
  cmd->add_option("-o,--output", flags->output, "Output folder: jobs/<name>/ per job, report.json, report.html")->required();
  cmd->add_option("--workers", flags->workers, "Local worker processes (each keeps its OpenCL context; default 1)");
  cmd->add_flag("--isolate", flags->isolate, "Run each job as a fresh retex process (a crash cannot take the worker)");
  cmd->add_option("--timeout", flags->timeout, "Seconds a job may run before it is killed and recorded (0 = none)");
  cmd->add_flag("--retry-failed", flags->retry_failed, "Rerun jobs that failed in an earlier run");
  cmd->add_option("--shard", flags->shard,
                  "Run shard i/n of the jobs (0-based; 'slurm' or unset: SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT)");
  cmd->add_option("--device-map", flags->device_map,
                  "Devices by local rank / worker, comma list (e.g. gpu,cpu); default --device or RETEX_DEVICE");
  cmd->add_flag("--dry-run", flags->dry_run, "Check the manifest and list the jobs' command lines; run nothing");
  CLI::Option* seed = cmd->get_option("--seed");
  cmd->callback([flags, seed] {
    flags->seed_given = seed->count() > 0;
    runBatch(*flags);
  });
  // The worker process of a local run (started by `retex batch`, not by users).
  CLI::App* worker = app.add_subcommand("batch-worker", "")->group("");
  worker->callback([] {
    keepContextsAcrossCommands(true);
    reportWorker("local");
    const int code = batch::workerLoop(0, 3, runCommandInProcess);
    if (code != 0) throw Interrupted(code - 128);
  });
}

}  // namespace retex::app
