// A progress bar on stderr: redrawn in place on a terminal, a line every 10% otherwise; and/or a
// callback (the Python module's `progress=`), called at most every 200 ms and once at the end.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>
#include <string>

namespace vslcuts {

// (done, total) in the bar's units; called from whichever thread advanced the bar.
using ProgressCallback = std::function<void(uint64_t done, uint64_t total)>;

class Progress {
 public:
  Progress(std::string label, uint64_t total, bool quiet, ProgressCallback callback = {});
  ~Progress();
  void add(uint64_t n);
  void done();

 private:
  void draw(uint64_t cur, bool final);
  std::string label_;
  uint64_t total_;
  bool quiet_, tty_, finished_ = false;
  std::atomic<uint64_t> count_{0};
  std::mutex mu_;
  int lastDecile_ = -1;
  std::chrono::steady_clock::time_point start_, lastDraw_, lastCall_;
  ProgressCallback callback_;
};

}  // namespace vslcuts
