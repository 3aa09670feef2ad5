#include "core/interrupt.h"

#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <set>
#include <string>
#include <thread>

#include <pthread.h>
#include <unistd.h>

namespace retex {

namespace {

std::atomic<int> g_signal{0};
std::atomic<bool> g_installed{false};

// Never destroyed: the watcher may use it while static destructors run at exit.
struct Registry {
  std::recursive_mutex commit;
  std::mutex paths_mutex;
  std::set<std::filesystem::path> paths;
};
Registry& registry() {
  static Registry* r = new Registry;
  return *r;
}

const char* signalName(int sig) {
  switch (sig) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    case SIGKILL: return "SIGKILL";
    default: return "a signal";
  }
}

void removeRegistered() {
  Registry& r = registry();
  std::lock_guard<std::mutex> g(r.paths_mutex);
  for (const auto& p : r.paths) {
    std::error_code ec;
    // Twice: a file created in a folder between the listing and its removal.
    if (std::filesystem::remove_all(p, ec) == static_cast<std::uintmax_t>(-1) || ec)
      std::filesystem::remove_all(p, ec);
  }
  r.paths.clear();
}

void watch(sigset_t set, int grace_ms) {
  int sig = 0;
  while (sigwait(&set, &sig) != 0) {
  }
  g_signal.store(sig);
  // Give the work the grace period to reach a poll point and unwind; a second signal ends it.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(grace_ms);
  for (;;) {
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::steady_clock::duration::zero()) break;
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(left).count();
    timespec ts{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
    if (sigtimedwait(&set, nullptr, &ts) > 0) break;
  }
  std::unique_lock<std::recursive_mutex> lock(registry().commit);
  removeRegistered();
  const std::string line = std::string("error: interrupted by ") + signalName(sig) +
                           " (the work did not stop within the grace period; temporary outputs removed)\n";
  [[maybe_unused]] ssize_t n = ::write(STDERR_FILENO, line.data(), line.size());
  ::_exit(128 + sig);
}

int parseSignal(std::string_view s) {
  if (s.empty() || s == "INT" || s == "SIGINT") return SIGINT;
  if (s == "TERM" || s == "SIGTERM") return SIGTERM;
  if (s == "KILL" || s == "SIGKILL") return SIGKILL;
  return 0;
}

}  // namespace

Interrupted::Interrupted(int signal)
    : Error(fmt::format("interrupted by {}", signalName(signal))), signal_(signal) {}

void installInterruptHandling(int grace_ms) {
  if (g_installed.exchange(true)) return;
  if (grace_ms < 0) {
    grace_ms = 3000;
    if (const char* env = std::getenv("RETEX_INTERRUPT_GRACE_MS"); env && *env) grace_ms = std::max(0, std::atoi(env));
  }
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  std::thread(watch, set, grace_ms).detach();
}

int interruptSignal() { return g_signal.load(std::memory_order_relaxed); }

void checkInterrupt() {
  if (const int sig = interruptSignal()) throw Interrupted(sig);
}

void testKillPoint(std::string_view name) {
  const char* target = std::getenv("RETEX_TEST_STOP_AT");
  if (!target || !*target) return;
  std::string_view t(target);
  const size_t colon = t.rfind(':');
  if (colon != std::string_view::npos && t.substr(0, colon) == name && parseSignal(t.substr(colon + 1)) == SIGKILL)
    ::kill(::getpid(), SIGKILL);
}

void stopPoint(std::string_view name) {
  const char* target = std::getenv("RETEX_TEST_STOP_AT");
  if (target && *target) {
    std::string_view t(target), sig_text;
    if (const size_t colon = t.rfind(':'); colon != std::string_view::npos) {
      sig_text = t.substr(colon + 1);
      t = t.substr(0, colon);
    }
    if (t == name) {
      const int sig = parseSignal(sig_text);
      if (sig == SIGKILL) ::kill(::getpid(), SIGKILL);
      if (sig != 0) {
        if (!g_installed.load()) throw Interrupted(sig);
        ::kill(::getpid(), sig);
        for (int i = 0; i < 2000 && interruptSignal() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
  }
  checkInterrupt();
}

void registerTemporary(const std::filesystem::path& path) {
  Registry& r = registry();
  std::lock_guard<std::mutex> g(r.paths_mutex);
  r.paths.insert(path);
}

void unregisterTemporary(const std::filesystem::path& path) {
  Registry& r = registry();
  std::lock_guard<std::mutex> g(r.paths_mutex);
  r.paths.erase(path);
}

std::unique_lock<std::recursive_mutex> commitLock() { return std::unique_lock<std::recursive_mutex>(registry().commit); }

}  // namespace retex
