#pragma once
// Interruption (SIGINT, SIGTERM) and the registry of temporary outputs.
//
// `retex` calls installInterruptHandling() first thing: the two signals are blocked in
// every thread (threads started later inherit the mask) and a watcher thread takes them
// with sigwait. A signal sets a flag that the work polls (checkInterrupt(), Progress,
// Summary stages, stopPoint()): the work throws Interrupted, the stack unwinds, every
// AtomicFile / StagedDir removes its temporary, and main() exits 128 + signal (130, 143).
// Work that does not reach a poll point within the grace period (a long kernel) is
// stopped by the watcher itself: it takes the commit lock (so no output is half moved
// into place), removes every registered temporary and calls _exit(128 + signal).
// Without installInterruptHandling() (library users, unit tests) nothing changes:
// checkInterrupt() never throws.
//
// A test-only hook makes interruption deterministic: RETEX_TEST_STOP_AT="<point>[:SIG]"
// (SIG = INT (default), TERM or KILL) sends SIG to the process when stopPoint(<point>)
// is reached; INT/TERM then throw Interrupted right there, KILL dies on the spot
// (leaving the debris that the next run's stale-temp sweep removes).
#include <filesystem>
#include <mutex>
#include <string_view>

#include "core/error.h"

namespace retex {

// The work was stopped by a signal. Exit code 128 + signal().
class Interrupted : public Error {
 public:
  explicit Interrupted(int signal);
  int signal() const { return signal_; }

 private:
  int signal_;
};

// Blocks SIGINT/SIGTERM in the calling thread and starts the watcher. Call once, before
// any other thread exists. `grace_ms` < 0: RETEX_INTERRUPT_GRACE_MS or 3000.
void installInterruptHandling(int grace_ms = -1);

// The signal received (0 = none).
int interruptSignal();
// Throws Interrupted when a signal was received.
void checkInterrupt();
// A named point of the work: the test hook's target, and an interruption check.
void stopPoint(std::string_view name);

// A point where only RETEX_TEST_STOP_AT="<name>:KILL" acts (dies on the spot): for places
// that must not throw, such as the middle of a commit.
void testKillPoint(std::string_view name);

// Temporaries the watcher removes when it must stop the process itself.
void registerTemporary(const std::filesystem::path& path);
void unregisterTemporary(const std::filesystem::path& path);
// Held while outputs are renamed into place; the watcher takes it before removing.
std::unique_lock<std::recursive_mutex> commitLock();

}  // namespace retex
