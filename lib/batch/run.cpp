#include "batch/run.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <map>
#include <thread>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "batch/store.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/interrupt.h"
#include "core/summary.h"
#include "io/image.h"

extern char** environ;

namespace retex::batch {

using json = nlohmann::json;

json Job::toJson() const {
  return {{"index", index}, {"name", name},         {"command", command}, {"argv", argv}, {"hash_argv", hash_argv},
          {"inputs", inputs}, {"outputs", outputs}, {"render", render},   {"deps", deps}};
}

Job Job::fromJson(const json& j) {
  Job o;
  o.index = j.at("index").get<std::size_t>();
  o.name = j.at("name").get<std::string>();
  o.command = j.at("command").get<std::string>();
  o.argv = j.at("argv").get<std::vector<std::string>>();
  o.hash_argv = j.at("hash_argv").get<std::vector<std::string>>();
  o.inputs = j.at("inputs").get<std::vector<std::string>>();
  o.outputs = j.at("outputs").get<std::vector<std::string>>();
  o.render = j.at("render").get<std::string>();
  o.deps = j.at("deps").get<std::vector<std::size_t>>();
  return o;
}

void RunSettings::check() const {
  if (out_dir.empty()) throw InvalidArgument("an output folder is required", "out_dir");
  if (!(timeout_s >= 0) || !std::isfinite(timeout_s))
    throw InvalidArgument(fmt::format("the timeout must be >= 0 seconds, got {}", timeout_s), "timeout_s");
  if (isolate && exe.empty()) throw InvalidArgument("--isolate needs the retex binary's path", "exe");
}

json RunSettings::toJson() const {
  return {{"out_dir", out_dir.string()}, {"isolate", isolate}, {"timeout_s", timeout_s}, {"retry_failed", retry_failed},
          {"exe", exe.string()},         {"device", device},   {"quiet", quiet}};
}

RunSettings RunSettings::fromJson(const json& j) {
  RunSettings s;
  s.out_dir = j.at("out_dir").get<std::string>();
  s.isolate = j.at("isolate").get<bool>();
  s.timeout_s = j.at("timeout_s").get<double>();
  s.retry_failed = j.at("retry_failed").get<bool>();
  s.exe = j.at("exe").get<std::string>();
  s.device = j.at("device").get<std::string>();
  s.quiet = j.at("quiet").get<bool>();
  return s;
}

json Outcome::toJson() const {
  return {{"index", index},         {"name", name},   {"status", status}, {"kept_failure", kept_failure},
          {"exit_code", exit_code}, {"signal", signal}, {"reason", reason}, {"ms", ms},
          {"stderr_tail", stderr_tail}};
}

Outcome Outcome::fromJson(const json& j) {
  Outcome o;
  o.index = j.at("index").get<std::size_t>();
  o.name = j.at("name").get<std::string>();
  o.status = j.at("status").get<std::string>();
  o.kept_failure = j.at("kept_failure").get<bool>();
  o.exit_code = j.at("exit_code").get<int>();
  o.signal = j.at("signal").get<int>();
  o.reason = j.at("reason").get<std::string>();
  o.ms = j.at("ms").get<double>();
  o.stderr_tail = j.at("stderr_tail").get<std::string>();
  return o;
}

namespace {

double nowMs() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string isoNow() {
  const auto t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

void writeJson(const fs::path& path, const json& j) {
  writeFileAtomic(path, j.dump(2, ' ', false, json::error_handler_t::replace) + "\n");
}

// Test-only hook (docs/batch.md): RETEX_TEST_BATCH_JOB_ENV="<job>=VAR=VALUE[;...]" sets VAR
// for the duration of that job (in the worker and its --isolate child), e.g.
// RETEX_TEST_STOP_AT=batch.written:KILL to stop it at a named point.
std::vector<std::pair<std::string, std::string>> jobTestEnv(const std::string& job) {
  std::vector<std::pair<std::string, std::string>> out;
  const char* spec = std::getenv("RETEX_TEST_BATCH_JOB_ENV");
  if (!spec) return out;
  std::string s(spec);
  for (size_t start = 0; start <= s.size();) {
    const size_t end = std::min(s.find(';', start), s.size());
    const std::string item = s.substr(start, end - start);
    const size_t eq1 = item.find('=');
    const size_t eq2 = eq1 == std::string::npos ? eq1 : item.find('=', eq1 + 1);
    if (eq2 != std::string::npos && item.substr(0, eq1) == job)
      out.emplace_back(item.substr(eq1 + 1, eq2 - eq1 - 1), item.substr(eq2 + 1));
    start = end + 1;
  }
  return out;
}

struct ScopedEnv {
  std::vector<std::pair<std::string, std::optional<std::string>>> saved;
  explicit ScopedEnv(const std::vector<std::pair<std::string, std::string>>& vars) {
    for (const auto& [k, v] : vars) {
      const char* old = std::getenv(k.c_str());
      saved.emplace_back(k, old ? std::optional<std::string>(old) : std::nullopt);
      ::setenv(k.c_str(), v.c_str(), 1);
    }
  }
  ~ScopedEnv() {
    for (auto it = saved.rbegin(); it != saved.rend(); ++it) {
      if (it->second) ::setenv(it->first.c_str(), it->second->c_str(), 1);
      else ::unsetenv(it->first.c_str());
    }
  }
};

struct ChildStatus {
  int exit_code = 0, signal = 0;
  bool timed_out = false, interrupted = false;
};

ChildStatus decode(int status) {
  ChildStatus c;
  if (WIFEXITED(status)) c.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) {
    c.signal = WTERMSIG(status);
    c.exit_code = 128 + c.signal;
  }
  return c;
}

// Waits for `pid`, killing it after `timeout_s` (0 = none) or on an interruption.
ChildStatus waitChild(pid_t pid, double timeout_s) {
  const double start = nowMs();
  int sleep_us = 200;
  for (;;) {
    int status = 0;
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return decode(status);
    if (r < 0 && errno != EINTR) throw Error(fmt::format("waitpid failed: {}", std::strerror(errno)));
    bool timed_out = timeout_s > 0 && nowMs() - start > timeout_s * 1000;
    bool interrupted = interruptSignal() != 0;
    if (timed_out || interrupted) {
      ::kill(pid, timed_out ? SIGKILL : SIGTERM);
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      ChildStatus c = decode(status);
      c.timed_out = timed_out;
      c.interrupted = interrupted && !timed_out;
      return c;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(sleep_us));
    sleep_us = std::min(sleep_us * 2, 5000);
  }
}

// posix_spawn of `exe argv...` with stdin from `in_fd` (-1 = /dev/null), stdout / stderr to
// the given files ("" = inherited) and `extra_fd` kept open as fd 3 (-1 = none). No fork:
// safe after OpenCL has started.
pid_t spawn(const fs::path& exe, const std::vector<std::string>& argv, int in_fd, const fs::path& out_file,
            const fs::path& err_file, int extra_fd) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (in_fd >= 0) posix_spawn_file_actions_adddup2(&fa, in_fd, 0);
  else posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  if (!out_file.empty()) posix_spawn_file_actions_addopen(&fa, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (!err_file.empty()) posix_spawn_file_actions_addopen(&fa, 2, err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (extra_fd >= 0) posix_spawn_file_actions_adddup2(&fa, extra_fd, 3);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, defaults;
  sigemptyset(&none);
  sigemptyset(&defaults);
  sigaddset(&defaults, SIGINT);
  sigaddset(&defaults, SIGTERM);
  sigaddset(&defaults, SIGPIPE);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  std::vector<char*> args;
  std::string arg0 = exe.string();
  args.push_back(arg0.data());
  std::vector<std::string> copy = argv;
  for (auto& a : copy) args.push_back(a.data());
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawn(&pid, exe.c_str(), &fa, &attr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) throw Error(fmt::format("cannot start '{}': {}", exe.string(), std::strerror(rc)));
  return pid;
}

// Runs `run(argv)` with stdout and stderr going to the given files.
int runRedirected(const InProcessRunner& run, const std::vector<std::string>& argv, const fs::path& out_file,
                  const fs::path& err_file) {
  std::cout.flush();
  std::cerr.flush();
  std::fflush(stdout);
  std::fflush(stderr);
  const int saved_out = ::dup(1), saved_err = ::dup(2);
  const int fo = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  const int fe = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (saved_out < 0 || saved_err < 0 || fo < 0 || fe < 0)
    throw Error(fmt::format("cannot open the job's log '{}': {}", err_file.string(), std::strerror(errno)));
  ::dup2(fo, 1);
  ::dup2(fe, 2);
  ::close(fo);
  ::close(fe);
  auto restore = [&] {
    std::cout.flush();
    std::cerr.flush();
    std::fflush(stdout);
    std::fflush(stderr);
    ::dup2(saved_out, 1);
    ::dup2(saved_err, 2);
    ::close(saved_out);
    ::close(saved_err);
  };
  int code = 1;
  try {
    code = run(argv);
  } catch (...) {
    restore();
    throw;
  }
  restore();
  return code;
}

void makeThumbnail(const fs::path& render, const fs::path& thumb) {
  std::error_code ec;
  if (render.empty() || !fs::is_regular_file(render, ec) || !io::isImageExtension(render)) return;
  try {
    io::ImageReadOptions ro;
    ro.channels = 3;
    ro.keep_alpha = false;
    cv::Mat img = io::readImage(render, ro);
    const double s = 160.0 / std::max(img.cols, img.rows);
    if (s < 1) cv::resize(img, img, cv::Size(std::max(1, int(img.cols * s)), std::max(1, int(img.rows * s))), 0, 0,
                          cv::INTER_AREA);
    io::writeImage(thumb, img);
  } catch (const std::exception&) {
    // A render that cannot be read gets no thumbnail; the report shows the job without one.
  }
}

std::function<json()>& workerInfo() {
  static std::function<json()> info;
  return info;
}

json jobSummary(const Job& job, const RunSettings& s, const Outcome& o, const std::string& hash) {
  json j{{"command", "batch-job"},
         {"retex_version", RETEX_VERSION},
         {"job", job.name},
         {"job_command", job.command},
         {"argv", job.argv},
         {"status", o.status},
         {"exit_code", o.exit_code},
         {"signal", o.signal},
         {"reason", o.reason},
         {"time_ms", o.ms},
         {"hash", hash},
         {"isolate", s.isolate},
         {"device", s.device},  // the worker's device ("" = the job's own --device, RETEX_DEVICE or auto)
         {"host", hostName()},
         {"pid", long(::getpid())},
         {"finished_at", isoNow()},
         {"inputs", job.inputs},
         {"outputs", job.outputs}};
  if (!o.stderr_tail.empty()) j["stderr_tail"] = o.stderr_tail;
  if (workerInfo()) j["worker"] = workerInfo()();
  return j;
}

void writeFailure(const Job& job, const RunSettings& s, const Outcome& o, const std::string& hash) {
  const JobPaths p = jobPaths(s.out_dir, job.name);
  writeJson(p.summary, jobSummary(job, s, o, hash));
  writeJson(p.failed, {{"hash", hash},
                       {"exit_code", o.exit_code},
                       {"signal", o.signal},
                       {"reason", o.reason},
                       {"time_ms", o.ms},
                       {"stderr_tail", o.stderr_tail},
                       {"finished_at", isoNow()}});
}

std::string safeHash(const Job& job) {
  try {
    return hashJob(job.command, job.hash_argv, job.inputs);
  } catch (const std::exception&) {
    return "";
  }
}

}  // namespace

void setWorkerInfo(std::function<json()> info) { workerInfo() = std::move(info); }

Outcome executeJob(const Job& job, const RunSettings& s, const InProcessRunner& run) {
  Outcome o;
  o.index = job.index;
  o.name = job.name;
  const double start = nowMs();
  const JobPaths p = jobPaths(s.out_dir, job.name);
  ensureDirectory(p.dir);
  std::optional<JobLock> lock = JobLock::acquire(p.lock);
  if (!lock) {
    o.status = "locked";
    return o;
  }
  std::string hash;
  try {
    hash = hashJob(job.command, job.hash_argv, job.inputs);
  } catch (const InvalidInput& e) {
    o.status = "failed";
    o.exit_code = 2;
    o.reason = "exit";
    o.stderr_tail = fmt::format("error: {}\n", e.what());
    writeFailure(job, s, o, "");
    return o;
  }
  if (const auto d = readMarker(p.done); d && (*d)["hash"] == hash) {
    o.status = "skipped";
    o.ms = d->value("time_ms", 0.0);
    return o;
  }
  if (const auto f = readMarker(p.failed); f && (*f)["hash"] == hash && !s.retry_failed) {
    o.status = "failed";
    o.kept_failure = true;
    o.exit_code = f->value("exit_code", 1);
    o.signal = f->value("signal", 0);
    o.reason = f->value("reason", std::string("exit"));
    o.stderr_tail = f->value("stderr_tail", std::string());
    return o;
  }
  // A previous attempt's markers first (so nothing claims the outputs while they go), then
  // its outputs, records and the temporaries a killed process left.
  {
    std::error_code ec;
    for (const fs::path& f : {p.done, p.failed, p.summary, p.thumb, p.log, p.stdout_}) fs::remove(f, ec);
    for (const auto& out : job.outputs) fs::remove_all(out, ec);
    removeStaleTemporaries(p.dir);
    for (const auto& e : fs::directory_iterator(p.dir, ec)) {
      const std::string n = e.path().filename().string();
      // Temporaries of this process's own earlier (interrupted) attempts are stale too.
      if (n.size() > 1 && n[0] == '.' && n.find(fmt::format("-{}", ::getpid())) != std::string::npos)
        fs::remove_all(e.path(), ec);
    }
  }
  const ScopedEnv env(jobTestEnv(job.name));
  stopPoint("batch.start");
  std::vector<std::string> argv = job.argv;
  if (!s.device.empty() && std::find(argv.begin(), argv.end(), "--device") == argv.end()) {
    argv.push_back("--device");
    argv.push_back(s.device);
  }
  ChildStatus cs;
  if (s.isolate) {
    const pid_t pid = spawn(s.exe, argv, -1, p.stdout_, p.log, -1);
    lock->addChild(long(pid));
    cs = waitChild(pid, s.timeout_s);
  } else {
    cs.exit_code = runRedirected(run, argv, p.stdout_, p.log);
    if (cs.exit_code >= 128 && interruptSignal() != 0) cs.interrupted = true;
  }
  o.ms = nowMs() - start;
  if (cs.interrupted) {
    // Neither done nor failed: a rerun redoes it.
    o.status = "interrupted";
    o.exit_code = cs.exit_code;
    return o;
  }
  o.exit_code = cs.exit_code;
  o.signal = cs.signal;
  json command_summary;
  try {
    command_summary = json::parse(readFile(p.stdout_));
  } catch (const std::exception&) {
    command_summary = nullptr;
  }
  if (cs.exit_code == 0 && cs.signal == 0) {
    stopPoint("batch.written");
    o.status = "done";
    json summary = jobSummary(job, s, o, hash);
    summary["command_summary"] = command_summary;
    writeJson(p.summary, summary);
    makeThumbnail(job.render, p.thumb);
    std::error_code ec;
    fs::remove(p.stdout_, ec);
    writeJson(p.done, {{"hash", hash}, {"time_ms", o.ms}, {"finished_at", isoNow()}, {"host", hostName()}});
    stopPoint("batch.marked");
  } else {
    o.status = "failed";
    o.reason = cs.timed_out ? "timeout" : cs.signal ? "signal" : "exit";
    o.stderr_tail = fileTail(p.log);
    if (command_summary.is_null()) {
      // Non-JSON stdout of a failed command goes into the log.
      std::error_code ec;
      fs::remove(p.stdout_, ec);
    }
    writeFailure(job, s, o, hash);
  }
  return o;
}

void recordFailure(const Job& job, const RunSettings& s, const Outcome& o) {
  const JobPaths p = jobPaths(s.out_dir, job.name);
  std::error_code ec;
  ensureDirectory(p.dir);
  Outcome copy = o;
  if (copy.stderr_tail.empty()) copy.stderr_tail = fileTail(p.log);
  writeFailure(job, s, copy, safeHash(job));
  fs::remove(p.lock, ec);
}

// ---------------------------------------------------------------------------------- scheduler

Scheduler::Scheduler(const std::vector<Job>& jobs)
    : jobs_(jobs), state_(jobs.size(), 0), dependents_(jobs.size()), unfinished_deps_(jobs.size(), 0) {
  for (const auto& j : jobs) {
    for (std::size_t d : j.deps) dependents_.at(d).push_back(j.index);
    unfinished_deps_.at(j.index) = j.deps.size();
    if (j.deps.empty()) ready_.insert(j.index);
  }
}

std::optional<std::size_t> Scheduler::next() {
  if (ready_.empty()) return std::nullopt;
  const std::size_t i = *ready_.begin();
  ready_.erase(ready_.begin());
  state_[i] = 1;
  return i;
}

void Scheduler::requeue(std::size_t index) {
  state_.at(index) = 0;
  ready_.insert(index);
}

std::vector<Outcome> Scheduler::finish(const Outcome& o) {
  std::vector<Outcome> blocked;
  if (state_.at(o.index) >= 2) return blocked;
  const bool ok = o.status == "done" || o.status == "skipped";
  state_[o.index] = ok ? 2 : 3;
  ready_.erase(o.index);
  ++finished_;
  if (ok) {
    for (std::size_t k : dependents_[o.index])
      if (--unfinished_deps_[k] == 0 && state_[k] == 0) ready_.insert(k);
    return blocked;
  }
  std::vector<std::size_t> stack = dependents_[o.index];
  while (!stack.empty()) {
    const std::size_t i = stack.back();
    stack.pop_back();
    if (state_[i] != 0) continue;
    state_[i] = 3;
    ready_.erase(i);
    ++finished_;
    Outcome b;
    b.index = i;
    b.name = jobs_[i].name;
    b.status = "blocked";
    b.reason = fmt::format("depends on '{}', which {}", o.name, o.status == "blocked" ? "was blocked" : "failed");
    blocked.push_back(b);
    for (std::size_t k : dependents_[i]) stack.push_back(k);
  }
  return blocked;
}

// ---------------------------------------------------------------------------------- stats

void RunStats::add(const Outcome& o) {
  if (o.status == "done") ++done;
  else if (o.status == "skipped") ++done, ++skipped;
  else if (o.status == "failed") ++failed;
  else if (o.status == "blocked") ++blocked;
  else if (o.status == "locked") ++locked;
  else if (o.status == "interrupted") ++interrupted;
  outcomes.push_back(o);
}

std::size_t RunStats::ran() const {
  std::size_t n = 0;
  for (const auto& o : outcomes) n += (o.status == "done" || (o.status == "failed" && !o.kept_failure)) ? 1 : 0;
  return n;
}

double RunStats::jobsPerMinute() const { return elapsed_ms > 0 ? double(ran()) / (elapsed_ms / 60000.0) : 0.0; }

std::string RunStats::line() const {
  const double rate = jobsPerMinute();
  std::string eta = "-";
  if (rate > 0 && remaining() > 0) {
    const long sec = long(std::lround(remaining() / rate * 60));
    eta = sec >= 3600 ? fmt::format("{}h{:02}m", sec / 3600, sec / 60 % 60) : fmt::format("{}m{:02}s", sec / 60, sec % 60);
  } else if (remaining() == 0) {
    eta = "0s";
  }
  std::string s = fmt::format("batch: {} done ({} skipped), {} failed, {} remaining", done, skipped, failed, remaining());
  if (blocked) s += fmt::format(", {} blocked", blocked);
  if (locked) s += fmt::format(", {} locked elsewhere", locked);
  return s + fmt::format(", {:.1f} jobs/min, ETA {}", rate, eta);
}

json RunStats::toJson() const {
  return {{"jobs", total},       {"done", done},         {"skipped", skipped}, {"ran", ran()},
          {"failed", failed},    {"blocked", blocked},   {"locked", locked},
          {"interrupted", interrupted}, {"elapsed_ms", elapsed_ms}, {"jobs_per_minute", jobsPerMinute()}};
}

namespace {

struct ProgressPrinter {
  bool quiet;
  bool tty = ::isatty(2) != 0;
  void print(const RunStats& st, bool last = false) const {
    if (quiet) return;
    if (tty) std::fprintf(stderr, "\r%s\x1b[K%s", st.line().c_str(), last ? "\n" : "");
    else std::fprintf(stderr, "%s\n", st.line().c_str());
    std::fflush(stderr);
  }
};

// Test-only hook: with RETEX_TEST_BATCH_KILL_RUN=1 a worker killed by SIGKILL takes the whole
// run with it (as `kill -9` of the process group would), so a stop point inside a job can
// kill the run at a named point. The coordinator makes itself a process-group leader for it.
bool killRunHook() {
  const char* v = std::getenv("RETEX_TEST_BATCH_KILL_RUN");
  return v && std::string(v) == "1";
}

bool readLine(int fd, std::string& buf, std::string& line, bool& eof) {
  for (;;) {
    const size_t nl = buf.find('\n');
    if (nl != std::string::npos) {
      line = buf.substr(0, nl);
      buf.erase(0, nl + 1);
      return true;
    }
    char tmp[65536];
    const ssize_t n = ::read(fd, tmp, sizeof tmp);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      eof = true;
      return false;
    }
    buf.append(tmp, size_t(n));
    if (buf.find('\n') == std::string::npos) return false;
  }
}

void writeAll(int fd, const std::string& s) {
  size_t off = 0;
  while (off < s.size()) {
    const ssize_t n = ::write(fd, s.data() + off, s.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error(fmt::format("cannot write to a worker: {}", std::strerror(errno)));
    off += size_t(n);
  }
}

struct Worker {
  pid_t pid = -1;
  int to = -1, from = -1;  // job pipe (write end), result pipe (read end)
  std::string buf;
  std::optional<std::size_t> job;
  double started = 0;
  std::string device;
};

Worker startWorker(const RunSettings& s, const std::string& device) {
  int jobs[2], results[2];
  if (::pipe2(jobs, O_CLOEXEC) != 0 || ::pipe2(results, O_CLOEXEC) != 0)
    throw Error(fmt::format("cannot create a pipe: {}", std::strerror(errno)));
  Worker w;
  w.device = device;
  w.pid = spawn(s.exe, {"batch-worker"}, jobs[0], "", "", results[1]);
  ::close(jobs[0]);
  ::close(results[1]);
  w.to = jobs[1];
  w.from = results[0];
  RunSettings ws = s;
  ws.device = device.empty() ? s.device : device;
  writeAll(w.to, ws.toJson().dump() + "\n");
  return w;
}

void stopWorker(Worker& w, bool kill_it) {
  if (w.to >= 0) ::close(w.to);
  if (kill_it && w.pid > 0) ::kill(w.pid, SIGKILL);
  int status;
  if (w.pid > 0)
    while (::waitpid(w.pid, &status, 0) < 0 && errno == EINTR) {
    }
  if (w.from >= 0) ::close(w.from);
  w = Worker{};
}

}  // namespace

RunStats runLocal(const std::vector<Job>& jobs, const RunSettings& settings, int workers,
                  const std::vector<std::string>& devices) {
  settings.check();
  RETEX_CHECK_INPUT(workers >= 1 && workers <= 1024, "--workers", "workers must be in 1..1024, got {}", workers);
  if (killRunHook()) ::setpgid(0, 0);
  ::signal(SIGPIPE, SIG_IGN);
  RunStats st;
  st.total = jobs.size();
  const double start = nowMs();
  ProgressPrinter progress{settings.quiet};
  Scheduler sched(jobs);
  std::vector<Worker> pool(std::size_t(std::min<std::size_t>(std::size_t(workers), std::max<std::size_t>(1, jobs.size()))));
  auto deviceOf = [&](std::size_t i) { return devices.empty() ? std::string() : devices[i % devices.size()]; };
  for (std::size_t i = 0; i < pool.size(); ++i) pool[i] = startWorker(settings, deviceOf(i));
  auto record = [&](const Outcome& o) {
    st.add(o);
    for (const auto& b : sched.finish(o)) st.add(b);
    st.elapsed_ms = nowMs() - start;
    progress.print(st);
  };
  try {
    while (!sched.allFinished()) {
      checkInterrupt();
      // Feed idle workers.
      for (std::size_t i = 0; i < pool.size(); ++i) {
        Worker& w = pool[i];
        if (w.job) continue;
        const auto next = sched.next();
        if (!next) break;
        if (w.pid < 0) w = startWorker(settings, deviceOf(i));
        w.job = *next;
        w.started = nowMs();
        try {
          writeAll(w.to, jobs[*next].toJson().dump() + "\n");
        } catch (const Error&) {
          // The worker died while idle: the poll below reports it; the job goes back.
        }
      }
      std::vector<pollfd> fds;
      std::vector<std::size_t> which;
      for (std::size_t i = 0; i < pool.size(); ++i)
        if (pool[i].job) {
          fds.push_back({pool[i].from, POLLIN, 0});
          which.push_back(i);
        }
      if (fds.empty()) {
        // Nothing running and nothing ready: cannot happen (the scheduler blocks the dependents
        // of failed jobs); guard against a spin.
        RETEX_CHECK(sched.allFinished(), "batch: no job is ready and none runs");
        break;
      }
      const int r = ::poll(fds.data(), nfds_t(fds.size()), 100);
      if (r < 0 && errno != EINTR) throw Error(fmt::format("poll failed: {}", std::strerror(errno)));
      for (std::size_t k = 0; k < fds.size(); ++k) {
        Worker& w = pool[which[k]];
        const Job& job = jobs[*w.job];
        if (fds[k].revents) {
          std::string line;
          bool eof = false;
          if (readLine(w.from, w.buf, line, eof)) {
            Outcome o = Outcome::fromJson(json::parse(line));
            w.job.reset();
            if (o.status == "interrupted") throw Interrupted(interruptSignal() ? interruptSignal() : SIGTERM);
            record(o);
            continue;
          }
          if (eof) {
            int status = 0;
            while (::waitpid(w.pid, &status, 0) < 0 && errno == EINTR) {
            }
            w.pid = -1;
            const ChildStatus cs = decode(status);
            if (killRunHook() && cs.signal == SIGKILL) ::kill(0, SIGKILL);
            Outcome o;
            o.index = job.index;
            o.name = job.name;
            o.status = "failed";
            o.reason = "worker";
            o.exit_code = cs.exit_code;
            o.signal = cs.signal;
            o.ms = nowMs() - w.started;
            recordFailure(job, settings, o);
            o.stderr_tail = fileTail(jobPaths(settings.out_dir, job.name).log);
            ::close(w.to);
            ::close(w.from);
            const std::string dev = w.device;
            w = Worker{};
            w.device = dev;
            record(o);
            continue;
          }
        }
        if (settings.timeout_s > 0 && nowMs() - w.started > settings.timeout_s * 1000) {
          Outcome o;
          o.index = job.index;
          o.name = job.name;
          o.status = "failed";
          o.reason = "timeout";
          o.signal = SIGKILL;
          o.exit_code = 128 + SIGKILL;
          o.ms = nowMs() - w.started;
          const std::string dev = w.device;
          stopWorker(w, true);
          w.device = dev;
          recordFailure(job, settings, o);
          o.stderr_tail = fileTail(jobPaths(settings.out_dir, job.name).log);
          record(o);
        }
      }
    }
  } catch (...) {
    for (auto& w : pool) {
      if (w.pid > 0) ::kill(w.pid, SIGTERM);
      stopWorker(w, false);
    }
    throw;
  }
  for (auto& w : pool) stopWorker(w, false);
  st.elapsed_ms = nowMs() - start;
  progress.print(st, true);
  return st;
}

int workerLoop(int in_fd, int out_fd, const InProcessRunner& run) {
  // Dies with the coordinator (kill -9 of the run takes its workers along).
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  std::string buf, line;
  bool eof = false;
  auto nextLine = [&]() -> bool {
    while (!eof) {
      if (readLine(in_fd, buf, line, eof)) return true;
    }
    return false;
  };
  if (!nextLine()) return 0;
  const RunSettings settings = RunSettings::fromJson(json::parse(line));
  while (nextLine()) {
    const Job job = Job::fromJson(json::parse(line));
    Outcome o;
    try {
      o = executeJob(job, settings, run);
    } catch (const Interrupted&) {
      o.index = job.index;
      o.name = job.name;
      o.status = "interrupted";
      writeAll(out_fd, o.toJson().dump(-1, ' ', false, json::error_handler_t::replace) + "\n");
      return 128 + interruptSignal();
    } catch (const std::exception& e) {
      o.index = job.index;
      o.name = job.name;
      o.status = "failed";
      o.exit_code = exitCodeFor(e);
      o.reason = "exit";
      o.stderr_tail = fmt::format("error: {}\n", e.what());
      try {
        recordFailure(job, settings, o);
      } catch (const std::exception&) {
      }
    }
    writeAll(out_fd, o.toJson().dump(-1, ' ', false, json::error_handler_t::replace) + "\n");
  }
  return 0;
}

RunStats runShard(const std::vector<Job>& jobs, const RunSettings& settings, int shard, int count,
                  const InProcessRunner& run) {
  settings.check();
  RETEX_CHECK_INPUT(count >= 1 && shard >= 0 && shard < count, "--shard", "shard must be i/n with 0 <= i < n, got {}/{}",
                    shard, count);
  RunStats st;
  const double start = nowMs();
  ProgressPrinter progress{settings.quiet};
  std::vector<int> state(jobs.size(), 0);  // 0 not yet, 2 ok, 3 failed / blocked
  std::vector<Outcome> results(jobs.size());
  // Runs job i after its dependencies; a job locked by a live process is waited for.
  std::function<bool(std::size_t)> ensure = [&](std::size_t i) -> bool {
    if (state[i]) return state[i] == 2;
    for (std::size_t d : jobs[i].deps)
      if (!ensure(d)) {
        Outcome b;
        b.index = i;
        b.name = jobs[i].name;
        b.status = "blocked";
        b.reason = fmt::format("depends on '{}', which did not finish", jobs[d].name);
        state[i] = 3;
        results[i] = b;
        return false;
      }
    for (;;) {
      checkInterrupt();
      Outcome o = executeJob(jobs[i], settings, run);
      if (o.status == "interrupted") throw Interrupted(interruptSignal() ? interruptSignal() : SIGTERM);
      if (o.status != "locked") {
        state[i] = (o.status == "done" || o.status == "skipped") ? 2 : 3;
        results[i] = o;
        return state[i] == 2;
      }
      // Another shard runs it: wait for its marker (a dependency of ours) or move on.
      bool mine = int(i % std::size_t(count)) == shard;
      if (mine) {
        state[i] = 3;
        results[i] = o;
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  };
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (int(i % std::size_t(count)) != shard) continue;
    ++st.total;
    ensure(i);
    st.add(results[i]);
    st.elapsed_ms = nowMs() - start;
    progress.print(st);
  }
  st.elapsed_ms = nowMs() - start;
  progress.print(st, true);
  return st;
}

// ---------------------------------------------------------------------------------- report

namespace {
std::string html(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}
}  // namespace

json writeReport(const std::vector<Job>& jobs, const fs::path& out_dir, const json& run_info) {
  json list = json::array();
  std::map<std::string, std::size_t> counts{{"done", 0}, {"failed", 0}, {"running", 0}, {"pending", 0}};
  double total_ms = 0;
  for (const auto& job : jobs) {
    const JobPaths p = jobPaths(out_dir, job.name);
    json e{{"name", job.name}, {"command", job.command}, {"dir", fs::relative(p.dir, out_dir).generic_string()}};
    std::error_code ec;
    if (const auto d = readMarker(p.done)) {
      e["status"] = "done";
      e["time_ms"] = d->value("time_ms", 0.0);
      total_ms += d->value("time_ms", 0.0);
      if (fs::exists(p.thumb, ec)) e["thumb"] = fs::relative(p.thumb, out_dir).generic_string();
      if (!job.render.empty() && fs::exists(job.render, ec))
        e["render"] = fs::relative(job.render, out_dir).generic_string();
    } else if (const auto f = readMarker(p.failed)) {
      e["status"] = "failed";
      e["exit_code"] = f->value("exit_code", 1);
      e["signal"] = f->value("signal", 0);
      e["reason"] = f->value("reason", std::string());
      e["stderr_tail"] = f->value("stderr_tail", std::string());
    } else {
      bool alive = false;
      JobLock::holder(p.lock, &alive);
      e["status"] = alive ? "running" : "pending";
    }
    ++counts[e["status"].get<std::string>()];
    list.push_back(e);
  }
  json report{{"command", "batch-report"},
              {"retex_version", RETEX_VERSION},
              {"written_at", isoNow()},
              {"counts", counts},
              {"total_job_ms", total_ms},
              {"run", run_info},
              {"jobs", list}};
  writeJson(out_dir / "report.json", report);
  std::string h =
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>retex batch report</title>\n<style>"
      "body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse}td,th{border:1px solid #ccc;"
      "padding:4px 8px;vertical-align:middle}tr.failed{background:#fdd}tr.pending,tr.running{background:#ffd}"
      "pre{margin:0;font-size:11px;max-width:60em;white-space:pre-wrap}</style></head><body>\n";
  h += fmt::format("<h1>retex batch report</h1>\n<p>{} jobs: {} done, {} failed, {} running, {} pending. Written {}.</p>\n",
                   jobs.size(), counts["done"], counts["failed"], counts["running"], counts["pending"], isoNow());
  h += "<table>\n<tr><th>#</th><th>job</th><th>command</th><th>status</th><th>time (s)</th><th>render</th><th>log</th></tr>\n";
  for (std::size_t i = 0; i < list.size(); ++i) {
    const json& e = list[i];
    const std::string status = e["status"].get<std::string>();
    const std::string dir = e["dir"].get<std::string>();
    std::string render = "";
    if (e.contains("thumb")) {
      const std::string target = e.contains("render") ? e["render"].get<std::string>() : e["thumb"].get<std::string>();
      render = fmt::format("<a href=\"{}\"><img src=\"{}\" alt=\"{}\"></a>", html(target), html(e["thumb"].get<std::string>()),
                           html(e["name"].get<std::string>()));
    }
    std::string detail = status;
    if (status == "failed")
      detail += fmt::format(" ({}{})<pre>{}</pre>", e["reason"].get<std::string>(),
                            e["signal"].get<int>() ? fmt::format(", signal {}", e["signal"].get<int>())
                                                   : fmt::format(", exit {}", e["exit_code"].get<int>()),
                            html(e["stderr_tail"].get<std::string>()));
    h += fmt::format(
        "<tr class=\"{}\"><td>{}</td><td><a href=\"{}/summary.json\">{}</a></td><td>{}</td><td>{}</td><td>{}</td>"
        "<td>{}</td><td><a href=\"{}/log.txt\">log</a></td></tr>\n",
        status, i, html(dir), html(e["name"].get<std::string>()), html(e["command"].get<std::string>()), detail,
        e.contains("time_ms") ? fmt::format("{:.2f}", e["time_ms"].get<double>() / 1000) : "", render, html(dir));
  }
  h += "</table>\n</body></html>\n";
  writeFileAtomic(out_dir / "report.html", h);
  return report;
}

}  // namespace retex::batch
