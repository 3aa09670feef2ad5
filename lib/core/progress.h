#pragma once
// A progress line on stderr for long work. Shown only when stderr is a TTY and
// --quiet is off; otherwise every call is a no-op.
#include <chrono>
#include <cstddef>
#include <optional>
#include <string>

namespace retex {

class Progress {
 public:
  // `label`: what is being done; `total`: number of steps (0 = unknown).
  Progress(std::string label, std::size_t total);
  ~Progress();
  void advance(std::size_t steps = 1);  // adds `steps` done and redraws (rate-limited); an interruption point (may throw Interrupted)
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

// Draws a Progress from (done, total) calls, as the on_progress options of lib/synth
// make them: the line starts at the first call with its total.
//   ProgressFeed feed("inpaint");
//   options.on_progress = std::ref(feed);
//   ... run ...; feed.finish();
class ProgressFeed {
 public:
  explicit ProgressFeed(std::string label) : label_(std::move(label)) {}
  void operator()(std::size_t done, std::size_t total);
  void finish();

 private:
  std::string label_;
  std::optional<Progress> progress_;
  std::size_t shown_ = 0;
};

}  // namespace retex
