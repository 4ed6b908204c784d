#include "core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace vslcuts {

Progress::Progress(std::string label, uint64_t total, bool quiet, ProgressCallback callback)
    : label_(std::move(label)),
      total_(total ? total : 1),
      quiet_(quiet),
      tty_(isatty(2)),
      callback_(std::move(callback)) {
  start_ = lastDraw_ = lastCall_ = std::chrono::steady_clock::now();
}

Progress::~Progress() { done(); }

void Progress::add(uint64_t n) {
  uint64_t cur = count_.fetch_add(n) + n;
  if (quiet_ && !callback_) return;
  auto now = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
  if (!lock.owns_lock()) return;
  if (callback_ && now - lastCall_ >= std::chrono::milliseconds(200)) {
    lastCall_ = now;
    callback_(std::min(cur, total_), total_);
  }
  if (quiet_ || (tty_ && now - lastDraw_ < std::chrono::milliseconds(200))) return;
  lastDraw_ = now;
  draw(cur, false);
}

void Progress::done() {
  if (finished_) return;
  finished_ = true;
  if (callback_) callback_(std::min(count_.load(), total_), total_);
  if (!quiet_) draw(count_.load(), true);
}

void Progress::draw(uint64_t cur, bool final) {
  double frac = std::min(1.0, double(cur) / double(total_));
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  double eta = frac > 0 ? secs * (1 - frac) / frac : 0;
  if (tty_) {
    const int width = 30;
    int filled = int(frac * width);
    std::fprintf(stderr, "\r%s [%.*s%*s] %5.1f%% %6.1fs eta %6.1fs", label_.c_str(), filled,
                 "==============================", width - filled, "", 100 * frac, secs, eta);
    if (final) std::fprintf(stderr, "\n");
  } else {
    int decile = int(frac * 10);
    if (decile != lastDecile_ || final) {
      if (final && decile == lastDecile_) return;
      lastDecile_ = decile;
      std::fprintf(stderr, "%s %3d%% (%.1fs)\n", label_.c_str(), decile * 10, secs);
    }
  }
  std::fflush(stderr);
}

}  // namespace vslcuts
