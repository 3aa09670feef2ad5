// `retex batch` end to end (issue 25): job folders, records and the report; resumption after
// kill -9 at several points; failures, crashes, timeouts recorded while the run goes on;
// bad manifests refused before anything runs; shards with locks; MPI ranks.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <set>

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "batch/store.h"
#include "cli_support.h"
#include "io/image.h"

using namespace retex;
using namespace retex::test;

namespace {

// A small exemplar (a few coloured stripes with noise) under `dir`.
void writeExemplar(const fs::path& path, int seed) {
  cv::Mat img(24, 24, CV_32FC3);
  cv::RNG rng(std::uint64_t(seed) + 1);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const float s = float((x + seed * 3) % 6) / 6.0f;
      img.at<cv::Vec3f>(y, x) = {s, float(rng.uniform(0.0, 1.0)), 1.0f - s};
    }
  io::writeImage(path, img);
}

// A folder with ex0.png..ex{n-1}.png and a manifest of one synth job per exemplar (through a
// generator) plus `extra_jobs` (JSON text of more "jobs" entries).
fs::path writeScene(const std::string& tag, int n, const std::string& extra_jobs = "", const std::string& gen_options = "") {
  const fs::path dir = freshTempDir(tag);
  fs::create_directories(dir / "textures");
  for (int i = 0; i < n; ++i) writeExemplar(dir / "textures" / fmt::format("ex{}.png", i), i);
  const std::string manifest = fmt::format(
      R"({{"retex_batch": 1, "jobs": [{}],
  "generate": [{{"name": "s-{{tex.stem}}", "command": "synth", "for_each": {{"tex": {{"glob": "textures/*.png"}}}},
                "options": {{"--exemplar": "{{tex}}", "--size": "32x32", "--method": "quilt"{}}}}}]}})",
      extra_jobs, gen_options);
  writeBytes(dir / "manifest.json", manifest);
  return dir;
}

CommandResult runBatch(const fs::path& dir, const std::string& args, const std::string& env = "") {
  return runCommand(fmt::format("cd {} && {} {} batch manifest.json -o out {} --json", quote(dir), env,
                                quote(retexBinary()), args));
}

nlohmann::json readJson(const fs::path& p) { return nlohmann::json::parse(readBytes(p)); }

std::vector<std::string> doneJobs(const fs::path& out) {
  std::vector<std::string> names;
  if (!fs::exists(out / "jobs")) return names;
  for (const auto& e : fs::directory_iterator(out / "jobs"))
    if (fs::exists(e.path() / "done.json")) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

bool haveMpirun() { return std::system("command -v mpirun >/dev/null 2>&1") == 0; }

}  // namespace

TEST_CASE("batch: one folder per job with log, summary.json, done marker, and report.json + report.html",
          "[cli][batch]") {
  const fs::path dir = writeScene("batch_basic", 3);
  const CommandResult r = runBatch(dir, "");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["command"] == "batch");
  CHECK(j["mode"] == "local");
  CHECK(j["jobs"] == 3);
  CHECK(j["done"] == 3);
  CHECK(j["ran"] == 3);
  CHECK(j["failed"] == 0);
  // The progress line: done / failed / remaining, rate, ETA.
  CHECK(r.err.find("batch: 3 done (0 skipped), 0 failed, 0 remaining") != std::string::npos);
  CHECK(r.err.find("jobs/min, ETA") != std::string::npos);
  const fs::path out = dir / "out";
  for (const char* name : {"s-ex0", "s-ex1", "s-ex2"}) {
    CAPTURE(name);
    const fs::path jd = out / "jobs" / name;
    CHECK(fs::exists(jd / "output.png"));
    CHECK(fs::exists(jd / "log.txt"));
    CHECK(fs::exists(jd / "thumb.png"));
    const nlohmann::json s = readJson(jd / "summary.json");
    CHECK(s["status"] == "done");
    CHECK(s["job"] == name);
    CHECK(s["job_command"] == "synth");
    CHECK(s["command_summary"]["command"] == "synth");  // the command's own --json summary
    CHECK(s["command_summary"]["width"] == 32);
    const nlohmann::json d = readJson(jd / "done.json");
    CHECK(d["hash"].get<std::string>().size() == 64);
    CHECK(d["hash"] == s["hash"]);
  }
  CHECK(hiddenFiles(out).empty());  // no temporaries left
  // One long-lived worker ran the three jobs in its own process with one OpenCL context.
  const nlohmann::json w0 = readJson(out / "jobs/s-ex0/summary.json")["worker"];
  const nlohmann::json w2 = readJson(out / "jobs/s-ex2/summary.json")["worker"];
  CHECK(w0["pid"] == w2["pid"]);
  CHECK(w0["jobs_in_process"] == 1);
  CHECK(w2["jobs_in_process"] == 3);
  CHECK(w2["opencl_contexts_created"] == 1);
  // --device-map: worker i gives its jobs device i (mod the list); the first two jobs go to
  // workers 0 and 1 as the run starts.
  REQUIRE(runCommand(fmt::format("cd {} && {} batch manifest.json -o out_map --workers 2 --device-map cpu,0:0 --quiet",
                                 quote(dir), quote(retexBinary())))
              .exit_code == 0);
  std::set<std::string> devices;
  for (const char* name : {"s-ex0", "s-ex1", "s-ex2"})
    devices.insert(readJson(dir / "out_map/jobs" / name / "summary.json")["device"].get<std::string>());
  CHECK(devices == std::set<std::string>{"cpu", "0:0"});
  const nlohmann::json rep = readJson(out / "report.json");
  CHECK(rep["counts"]["done"] == 3);
  REQUIRE(rep["jobs"].size() == 3);
  CHECK(rep["jobs"][0]["thumb"] == "jobs/s-ex0/thumb.png");
  const std::string html = readBytes(out / "report.html");
  CHECK(html.find("<img src=\"jobs/s-ex1/thumb.png\"") != std::string::npos);
  CHECK(html.find("<table>") != std::string::npos);
  // The same seed gives the same outputs: a second folder run from scratch matches.
  const CommandResult r2 = runCommand(fmt::format("cd {} && {} batch manifest.json -o out2 --quiet", quote(dir),
                                                  quote(retexBinary())));
  REQUIRE(r2.exit_code == 0);
  CHECK(readBytes(out / "jobs/s-ex2/output.png") == readBytes(dir / "out2/jobs/s-ex2/output.png"));
}

TEST_CASE("batch: a rerun skips finished jobs and redoes those whose inputs or options changed", "[cli][batch]") {
  const fs::path dir = writeScene("batch_rerun", 3);
  REQUIRE(runBatch(dir, "").exit_code == 0);
  const std::string marker1 = readBytes(dir / "out/jobs/s-ex1/done.json");
  CommandResult r = runBatch(dir, "");
  REQUIRE(r.exit_code == 0);
  nlohmann::json j = parseJson(r.out);
  CHECK(j["skipped"] == 3);
  CHECK(j["ran"] == 0);
  CHECK(readBytes(dir / "out/jobs/s-ex1/done.json") == marker1);
  // An input's contents change: only that job is redone.
  writeExemplar(dir / "textures/ex1.png", 7);
  r = runBatch(dir, "");
  REQUIRE(r.exit_code == 0);
  j = parseJson(r.out);
  CHECK(j["skipped"] == 2);
  CHECK(j["ran"] == 1);
  CHECK(readBytes(dir / "out/jobs/s-ex1/done.json") != marker1);
  // A job reading an earlier job's output ("@name") is skipped too, and redone when that output changes.
  writeBytes(dir / "chain.json", R"({"retex_batch": 1, "jobs": [
      {"name": "base", "command": "synth", "options": {"--exemplar": "textures/ex2.png", "--size": "24x24"}},
      {"name": "grown", "command": "synth", "options": {"--exemplar": "@base", "--size": "40x40"}}]})");
  const std::string chain = fmt::format("cd {} && {} batch chain.json -o chain --json", quote(dir), quote(retexBinary()));
  REQUIRE(runCommand(chain).exit_code == 0);
  r = runCommand(chain);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(parseJson(r.out)["skipped"] == 2);
  writeExemplar(dir / "textures/ex2.png", 9);
  r = runCommand(chain);
  REQUIRE(r.exit_code == 0);
  CHECK(parseJson(r.out)["ran"] == 2);
  // An option changes (every generated job): all are redone; --seed given to the batch too.
  r = runBatch(dir, "--seed 5");
  REQUIRE(r.exit_code == 0);
  j = parseJson(r.out);
  CHECK(j["ran"] == 3);
  CHECK(readJson(dir / "out/jobs/s-ex0/summary.json")["command_summary"]["seed"] == 5);
}

TEST_CASE("batch: a failed job is recorded, the run goes on, it reruns only with --retry-failed", "[cli][batch]") {
  const fs::path dir = writeScene(
      "batch_failed", 2,
      R"({"name": "bad", "command": "synth", "options": {"--exemplar": "textures/ex0.png", "--size": "32x32", "--method": "nope"}},
         {"name": "after-bad", "command": "synth", "options": {"--exemplar": "@bad", "--size": "16x16"}})");
  CommandResult r = runBatch(dir, "");
  INFO(r.err);
  CHECK(r.exit_code == 1);
  nlohmann::json j = parseJson(r.out);
  CHECK(j["failed"] == 1);
  CHECK(j["blocked"] == 1);  // it depends on the failed job
  CHECK(j["done"] == 2);
  const nlohmann::json f = readJson(dir / "out/jobs/bad/failed.json");
  CHECK(f["exit_code"] == 2);
  CHECK(f["reason"] == "exit");
  CHECK(f["stderr_tail"].get<std::string>().find("error: method must be quilt") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "out/jobs/bad/done.json"));
  const nlohmann::json rep = readJson(dir / "out/report.json");
  CHECK(rep["counts"]["failed"] == 1);
  CHECK(rep["counts"]["pending"] == 1);
  CHECK(readBytes(dir / "out/report.html").find("error: method must be quilt") != std::string::npos);
  // Rerun: the failure is kept (not rerun), nothing else runs.
  r = runBatch(dir, "");
  CHECK(r.exit_code == 1);
  j = parseJson(r.out);
  CHECK(j["ran"] == 0);
  CHECK(j["failed"] == 1);
  // --retry-failed reruns it (and it fails again the same way).
  r = runBatch(dir, "--retry-failed");
  j = parseJson(r.out);
  CHECK(j["ran"] == 1);
  CHECK(j["failed"] == 1);
}

TEST_CASE("batch: crash, out of memory and --timeout of one job are recorded and the run goes on", "[cli][batch]") {
  const fs::path dir = writeScene(
      "batch_crash", 2,
      R"({"name": "huge", "command": "synth", "options": {"--exemplar": "textures/ex0.png", "--size": "16384x16384", "--method": "optimize"}},
         {"name": "slow", "command": "synth", "options": {"--exemplar": "textures/ex1.png", "--size": "2048x2048", "--method": "optimize"}})");
  // s-ex1 crashes (SIGKILL at a point inside the command); in-process, its worker dies and is replaced.
  const std::string crash = "RETEX_TEST_BATCH_JOB_ENV='s-ex1=RETEX_TEST_STOP_AT=synth.read_inputs:KILL'";
  for (const std::string mode : {"", "--isolate"}) {
    CAPTURE(mode);
    fs::remove_all(dir / "out");
    const CommandResult r = runBatch(dir, mode + " --timeout 3", crash);
    INFO(r.err);
    CHECK(r.exit_code == 1);
    const nlohmann::json j = parseJson(r.out);
    CHECK(j["failed"] == 3);
    CHECK(j["done"] == 1);
    if (!mode.empty()) {
      // --isolate: the job ran in a child; the worker itself opened no OpenCL context.
      CHECK(readJson(dir / "out/jobs/s-ex0/summary.json")["worker"]["opencl_contexts_created"] == 0);
    }
    const nlohmann::json c = readJson(dir / "out/jobs/s-ex1/failed.json");
    CHECK(c["signal"] == 9);
    CHECK(c["reason"] == (mode.empty() ? "worker" : "signal"));
    const nlohmann::json m = readJson(dir / "out/jobs/huge/failed.json");
    CHECK(m["exit_code"] == 1);
    CHECK(m["stderr_tail"].get<std::string>().find("of host memory") != std::string::npos);
    const nlohmann::json t = readJson(dir / "out/jobs/slow/failed.json");
    CHECK(t["reason"] == "timeout");
    CHECK(fs::exists(dir / "out/jobs/s-ex0/done.json"));
    CHECK(readJson(dir / "out/report.json")["counts"]["failed"] == 3);
  }
}

TEST_CASE("batch: kill -9 mid-run at several points loses nothing finished and redoes only the rest",
          "[cli][batch]") {
  // Points of job s-ex1 (the second of three): before it starts, inside the command, while its
  // output is being written (temporary written, not renamed), after its outputs but before its
  // marker, and just after its marker.
  for (const std::string point : {"batch.start", "synth.synthesize", "atomic.commit", "batch.written", "batch.marked"}) {
    CAPTURE(point);
    const fs::path dir = writeScene("batch_kill", 3);
    const std::string env = "RETEX_TEST_BATCH_KILL_RUN=1 RETEX_TEST_BATCH_JOB_ENV='s-ex1=RETEX_TEST_STOP_AT=" + point + ":KILL'";
    const CommandResult killed = runBatch(dir, "", env);
    CHECK(killed.exit_code == 137);  // the run was killed with SIGKILL
    const fs::path out = dir / "out";
    const std::string marker0 = readBytes(out / "jobs/s-ex0/done.json");
    const bool marked = point == "batch.marked";
    CHECK(doneJobs(out) == (marked ? std::vector<std::string>{"s-ex0", "s-ex1"} : std::vector<std::string>{"s-ex0"}));
    CHECK(fs::exists(out / "jobs/s-ex1/job.lock"));  // the dead run's lock, stale now
    if (point == "atomic.commit") CHECK_FALSE(hiddenFiles(out / "jobs/s-ex1").empty());  // the torn temporary
    const CommandResult r = runBatch(dir, "");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const nlohmann::json j = parseJson(r.out);
    CHECK(j["skipped"] == (marked ? 2 : 1));
    CHECK(j["ran"] == (marked ? 1 : 2));
    CHECK(readBytes(out / "jobs/s-ex0/done.json") == marker0);  // not redone
    CHECK(doneJobs(out) == std::vector<std::string>{"s-ex0", "s-ex1", "s-ex2"});
    CHECK(hiddenFiles(out).empty());  // stale temporaries removed
    CHECK_FALSE(fs::exists(out / "jobs/s-ex1/job.lock"));
    // The redone output is whole: the same bytes as an uninterrupted run's.
    REQUIRE(runCommand(fmt::format("cd {} && {} batch manifest.json -o ref --quiet", quote(dir), quote(retexBinary())))
                .exit_code == 0);
    CHECK(readBytes(out / "jobs/s-ex1/output.png") == readBytes(dir / "ref/jobs/s-ex1/output.png"));
  }
}

TEST_CASE("batch: a bad manifest is refused before anything runs, naming the job and field", "[cli][batch]") {
  const fs::path dir = freshTempDir("batch_bad");
  writeExemplar(dir / "ex.png", 0);
  struct Case {
    std::string jobs;
    std::string subject;
    std::string needle;
  };
  const std::string ok = R"({"name": "ok", "command": "synth", "options": {"--exemplar": "ex.png", "--size": "8x8"}})";
  const std::vector<Case> cases{
      {R"({"name": "a", "command": "synth", "options": {"--exemplar": "missing.png", "--size": "8x8"}})",
       "manifest.json jobs[1].options.--exemplar", "job 'a': --exemplar: no such file 'missing.png'"},
      {R"({"name": "a", "command": "sinth", "options": {}})", "manifest.json jobs[1].command",
       "job 'a': unknown command 'sinth'"},
      {R"({"name": "a", "command": "synth", "options": {"--exemplar": "ex.png", "--size": "8x8", "--bogus": 1}})",
       "manifest.json jobs[1].options", "job 'a': The following arguments were not expected: 1 --bogus"},
      {R"({"name": "a", "command": "synth", "options": {"--exemplar": "ex.png", "--size": "8x8", "--block": "big"}})",
       "manifest.json jobs[1].options", "job 'a': "},
      {R"({"name": "a", "command": "synth", "options": {"--exemplar": "ex.png"}})", "manifest.json jobs[1].options",
       "--size is required"},
      {R"({"name": "ok", "command": "synth", "options": {"--exemplar": "ex.png", "--size": "8x8"}})",
       "manifest.json jobs[1].name", "job 'ok': duplicated output name"},
      {R"({"name": "a", "command": "synth", "options": {"--exemplar": "ex.png", "--size": "8x8", "-o": "x.png"}})",
       "manifest.json jobs[1].options.-o", "-o is an output"},
      {R"({"name": "a", "command": "synth", "options": {"--exemplar": "@later", "--size": "8x8"}})",
       "manifest.json jobs[1].options.--exemplar", "'@later' names no earlier job"},
      {R"({"name": "a", "command": "synth", "options": {"--exemplar": "ex.png", "--size": "8x8", "--json": true}})",
       "manifest.json jobs[1].options.--json", "set by retex batch"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.jobs);
    writeBytes(dir / "manifest.json", R"({"retex_batch": 1, "jobs": [)" + ok + "," + c.jobs + "]}");
    const CommandResult r = runCommand(fmt::format("cd {} && {} batch manifest.json -o out", quote(dir), quote(retexBinary())));
    requireBadInput(r, c.subject, c.needle);
    CHECK_FALSE(fs::exists(dir / "out"));  // nothing ran, nothing was created
  }
  // Flags of the batch itself.
  writeBytes(dir / "manifest.json", R"({"retex_batch": 1, "jobs": [)" + ok + "]}");
  requireBadInput(runCommand(fmt::format("cd {} && {} batch manifest.json -o out --shard 2/2", quote(dir), quote(retexBinary()))),
                  "--shard", "needs 0 <= i < n");
  requireBadInput(runCommand(fmt::format("cd {} && {} batch manifest.json -o out --shard 0/2 --timeout 5", quote(dir),
                                         quote(retexBinary()))),
                  "--timeout", "needs --isolate");
  requireBadInput(runCommand(fmt::format("cd {} && {} batch nothere.json -o out", quote(dir), quote(retexBinary()))),
                  "nothere.json", "");
  CHECK_FALSE(fs::exists(dir / "out"));
  // --dry-run lists the command lines and runs nothing.
  const CommandResult dry =
      runCommand(fmt::format("cd {} && {} batch manifest.json -o out --dry-run", quote(dir), quote(retexBinary())));
  CHECK(dry.exit_code == 0);
  CHECK(dry.out.find("ok: retex synth --exemplar ") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "out"));
}

TEST_CASE("batch: --shard i/n and SLURM_ARRAY_* share one folder through per-job locks", "[cli][batch]") {
  const fs::path dir = writeScene("batch_shard", 5);
  CommandResult r = runBatch(dir, "--shard 0/2");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  nlohmann::json j = parseJson(r.out);
  CHECK(j["mode"] == "shard");
  CHECK(j["shard"] == "0/2");
  CHECK(j["jobs"] == 3);  // jobs 0, 2, 4
  CHECK(doneJobs(dir / "out") == std::vector<std::string>{"s-ex0", "s-ex2", "s-ex4"});
  CHECK(readJson(dir / "out/report.json")["counts"]["pending"] == 2);
  // Shard 1 of 2 from the job-array variables (task ids 1..2 here); a stale lock of a dead
  // process on job s-ex1 is taken over, a live one (this test's pid) on s-ex3 is respected.
  fs::create_directories(dir / "out/jobs/s-ex1");
  fs::create_directories(dir / "out/jobs/s-ex3");
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status;
  ::waitpid(child, &status, 0);
  writeBytes(dir / "out/jobs/s-ex1/job.lock", nlohmann::json{{"host", retex::batch::hostName()}, {"pid", long(child)}}.dump());
  writeBytes(dir / "out/jobs/s-ex3/job.lock", nlohmann::json{{"host", retex::batch::hostName()}, {"pid", long(::getpid())}}.dump());
  r = runBatch(dir, "", "SLURM_ARRAY_TASK_ID=2 SLURM_ARRAY_TASK_MIN=1 SLURM_ARRAY_TASK_COUNT=2");
  j = parseJson(r.out);
  CHECK(j["shard"] == "1/2");
  CHECK(j["locked"] == 1);
  CHECK(doneJobs(dir / "out") == std::vector<std::string>{"s-ex0", "s-ex1", "s-ex2", "s-ex4"});
  fs::remove(dir / "out/jobs/s-ex3/job.lock");
  // Two shards at once on one folder, the report merged from the markers.
  fs::remove_all(dir / "out");
  r = runCommand(fmt::format("cd {0} && ({1} batch manifest.json -o out --shard 0/2 --quiet & {1} batch manifest.json -o out "
                             "--shard 1/2 --quiet; wait) >/dev/null && {1} batch manifest.json -o out --shard 0/1 --json",
                             quote(dir), quote(retexBinary())));
  REQUIRE(r.exit_code == 0);
  j = parseJson(r.out);
  CHECK(j["skipped"] == 5);
  CHECK(readJson(dir / "out/report.json")["counts"]["done"] == 5);
}

TEST_CASE("batch: mpirun -np 3: rank 0 hands out jobs, a killed rank ends the run and the rerun resumes",
          "[cli][batch][mpi]") {
  if (!haveMpirun()) {
    WARN("SKIPPED: mpirun not found (Debian openmpi-bin)");
    return;
  }
  const fs::path dir = writeScene("batch_mpi", 4);
  const std::string mpirun = "mpirun --oversubscribe --allow-run-as-root -np 3";
  auto run = [&](const std::string& env, const std::string& args) {
    return runCommand(fmt::format("cd {} && {} {} -x RETEX_TEST_BATCH_JOB_ENV {} batch manifest.json -o out {} --json",
                                  quote(dir), env.empty() ? "RETEX_TEST_BATCH_JOB_ENV=" : env, mpirun, quote(retexBinary()), args));
  };
  // A rank killed (SIGKILL just before its job's marker) ends the MPI run.
  CommandResult r = run("RETEX_TEST_BATCH_JOB_ENV='s-ex2=RETEX_TEST_STOP_AT=batch.written:KILL'", "");
  CHECK(r.exit_code != 0);
  CHECK_FALSE(fs::exists(dir / "out/jobs/s-ex2/done.json"));
  const std::vector<std::string> before = doneJobs(dir / "out");
  r = run("", "");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  nlohmann::json j;
  REQUIRE_NOTHROW(j = nlohmann::json::parse(r.out.substr(r.out.find('{'))));
  CHECK(j["mode"] == "mpi");
  CHECK(j["workers"] == 2);
  CHECK(j["skipped"] == before.size());
  CHECK(doneJobs(dir / "out").size() == 4);
  CHECK(hiddenFiles(dir / "out").empty());
  // Each rank took its device from --device-map by its rank on the host (ranks 1 and 2 here).
  fs::remove_all(dir / "out_map");
  r = runCommand(fmt::format("cd {} && {} {} batch manifest.json -o out_map --device-map cpu,0:0 --quiet", quote(dir), mpirun,
                             quote(retexBinary())));
  REQUIRE(r.exit_code == 0);
  std::set<std::string> devices;
  for (const auto& name : doneJobs(dir / "out_map"))
    devices.insert(readJson(dir / "out_map/jobs" / name / "summary.json")["device"].get<std::string>());
  CHECK(devices == std::set<std::string>{"cpu", "0:0"});
  // With --isolate a job that crashes is recorded and the run goes on.
  fs::remove_all(dir / "out");
  r = run("RETEX_TEST_BATCH_JOB_ENV='s-ex1=RETEX_TEST_STOP_AT=synth.read_inputs:KILL'", "--isolate");
  CHECK(r.exit_code != 0);  // a job failed
  REQUIRE_NOTHROW(j = nlohmann::json::parse(r.out.substr(r.out.find('{'))));
  CHECK(j["failed"] == 1);
  CHECK(j["done"] == 3);
  CHECK(readJson(dir / "out/jobs/s-ex1/failed.json")["signal"] == 9);
}

TEST_CASE("batch: the example manifest of docs/examples checks out (dry run: every job parses, every input exists)",
          "[cli][batch]") {
  const fs::path example = sourceDir() / "docs" / "examples" / "batch_sample.json";
  const fs::path out = freshTempDir("batch_example") / "out";
  const CommandResult r = runCommand(fmt::format("{} batch {} -o {} --dry-run --json", quote(retexBinary()),
                                                 quote(example), quote(out)));
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = parseJson(r.out);
  CHECK(j["jobs"] == 5);  // the transfer, two propagations, two syntheses
  CHECK(j["job_list"][0]["command"] == "transfer");
  CHECK(j["job_list"][1]["name"] == "propagate-v000");
  CHECK_FALSE(fs::exists(out));
}
