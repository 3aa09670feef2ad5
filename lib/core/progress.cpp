#include "core/progress.h"

#include <algorithm>
#include <cstdio>
#include <unistd.h>

#include "core/interrupt.h"
#include "core/log.h"

namespace retex {

bool progressEnabled() { return !isQuiet() && ::isatty(STDERR_FILENO) == 1; }

Progress::Progress(std::string label, std::size_t total)
    : label_(std::move(label)), total_(total), visible_(progressEnabled()),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

Progress::~Progress() {
  if (!finished_) finish();
}

void Progress::advance(std::size_t steps) {
  done_ += steps;
  draw(false);
  checkInterrupt();
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (total_ > 0) done_ = total_;
  draw(true);
  if (visible_) std::fputc('\n', stderr);
}

void Progress::draw(bool force) {
  if (!visible_) return;
  auto now = std::chrono::steady_clock::now();
  if (!force && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  double secs = std::chrono::duration<double>(now - start_).count();
  if (total_ > 0) {
    int width = 30;
    int filled = static_cast<int>(width * done_ / total_);
    std::fprintf(stderr, "\r%s [%.*s%*s] %zu/%zu %.1fs", label_.c_str(), filled,
                 "==============================", width - filled, "", done_, total_, secs);
  } else {
    std::fprintf(stderr, "\r%s %zu %.1fs", label_.c_str(), done_, secs);
  }
  std::fflush(stderr);
}

void ProgressFeed::operator()(std::size_t done, std::size_t total) {
  if (!progress_) progress_.emplace(label_, total);
  const std::size_t step = done > shown_ ? done - shown_ : 0;
  shown_ = std::max(shown_, done);
  progress_->advance(step);
}

void ProgressFeed::finish() {
  if (progress_) progress_->finish();
}

}  // namespace retex
