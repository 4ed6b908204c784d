// Processes that render together (MPI ranks): the few operations the distributed phases need,
// behind an interface so that the library builds and runs without MPI (VSLCUTS_MPI=OFF, or a
// binary started without mpirun/srun: no ProcessGroup at all, everything runs in one process).
//
// Messages are byte strings. Waiting never spins on a core: receives poll with short sleeps
// (Open MPI's blocking calls busy-wait, which would steal a core from a rank's own threads), and
// every wait has a deadline (`timeoutSeconds`) after which the job is aborted with a message
// naming the rank and what it waited for, so a hung or vanished peer never hangs the job.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/error.h"

namespace vslcuts {

class ProcessGroup {
 public:
  virtual ~ProcessGroup() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // Every rank's bytes, in rank order (a collective: all ranks call it).
  virtual std::vector<std::string> allgather(const std::string& mine) = 0;
  // The bytes of `root` on every rank (a collective).
  virtual std::string broadcast(const std::string& bytes, int root) = 0;
  virtual void send(int to, int tag, const std::string& bytes) = 0;
  // The source of a message with this tag waiting from any rank, or -1 (does not wait).
  virtual int probe(int tag) = 0;
  // The next message with this tag from `from`, waiting up to timeoutSeconds (then aborts).
  virtual std::string recv(int from, int tag, const char* waitingFor) = 0;
  // Ends every rank of the job with this exit code (after printing `message` on this one).
  [[noreturn]] virtual void abort(const std::string& message, int code) = 0;

  // Agreement after a phase that may fail on some ranks only (e.g. loading the scene): every
  // rank passes its error ("" when it succeeded) and gets the first failing rank's error,
  // prefixed with its rank, or "" when all succeeded. A collective, so no rank runs ahead into
  // the next collective while another has failed.
  std::string agree(const std::string& error);

  double timeoutSeconds = 3600;
  uint64_t bytesSent = 0;  // by this rank, point to point and in collectives
};

// The sleeps of a polling wait: 20 us, doubling up to 1 ms (a message is seen within about a
// millisecond, and an idle rank costs no core). reset() after each message.
class Backoff {
 public:
  void pause() {
    std::this_thread::sleep_for(std::chrono::microseconds(us_));
    us_ = std::min(us_ * 2, 1000);
  }
  void reset() { us_ = 20; }

 private:
  int us_ = 20;
};

// An error every rank of a job knows of: each rank ends, rank 0 reports it.
struct AgreedError : Error {
  explicit AgreedError(const std::string& what) : Error(what) {}
};

// Runs `phase` (which may fail on some ranks only, e.g. loading a file) on every rank; when it
// fails on any, every rank throws AgreedError with the first failure. Without a process group the
// phase's own exception passes through; Interrupted always does.
void onEveryRank(ProcessGroup* processes, const std::function<void()>& phase);

// The process group this process was started in: non-null only when the binary was built with
// VSLCUTS_MPI and launched by an MPI launcher (mpirun, mpiexec, srun) with more than one rank.
// Initialises MPI on the first call; finalizeProcessGroup() ends it.
ProcessGroup* startProcessGroup(int* argc, char*** argv);
void finalizeProcessGroup();
// Whether this build can run distributed (VSLCUTS_MPI=ON).
bool mpiSupport();

// Byte packing for messages: plain values and arrays, read back in the same order.
class Packer {
 public:
  template <class T>
  void put(const T& v) {
    bytes.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void putBytes(const void* data, size_t n) { bytes.append(static_cast<const char*>(data), n); }
  std::string bytes;
};
class Unpacker {
 public:
  explicit Unpacker(const std::string& b) : bytes_(b) {}
  explicit Unpacker(std::string&&) = delete;  // it keeps a reference: not to a temporary
  template <class T>
  T get() {
    T v;
    getBytes(&v, sizeof v);
    return v;
  }
  void getBytes(void* data, size_t n);
  bool done() const { return pos_ == bytes_.size(); }

 private:
  const std::string& bytes_;
  size_t pos_ = 0;
};

}  // namespace vslcuts
