// A progress bar on stderr: redrawn in place on a terminal, a line every 10% otherwise.
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

namespace vslcuts {

class Progress {
 public:
  Progress(std::string label, uint64_t total, bool quiet);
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
  std::chrono::steady_clock::time_point start_, lastDraw_;
};

}  // namespace vslcuts
