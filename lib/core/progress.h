#pragma once
// A progress line on stderr for long work. Shown only when stderr is a TTY and
// --quiet is off; otherwise every call is a no-op.
#include <chrono>
#include <cstddef>
#include <string>

namespace retex {

class Progress {
 public:
  // `label`: what is being done; `total`: number of steps (0 = unknown).
  Progress(std::string label, std::size_t total);
  ~Progress();
  void advance(std::size_t steps = 1);  // adds `steps` done and redraws (rate-limited)
  void finish();                        // draws the final line and a newline
  bool visible() const { return visible_; }

 private:
  void draw(bool force);
  std::string label_;
  std::size_t total_, done_ = 0;
  bool visible_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

// True when progress should be drawn: stderr is a terminal and not quiet.
bool progressEnabled();

}  // namespace retex
