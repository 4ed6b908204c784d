// The MPI implementation of ProcessGroup (built with VSLCUTS_MPI=ON). Every wait is a poll with short,
// growing sleeps and a deadline: Open MPI's blocking calls spin on a core, which would take it
// from the rank's own render threads, and have no timeout.
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "core/process_group.h"

namespace vslcuts {

namespace {

class Waiter {
 public:
  Waiter(double timeout, int rank, const char* what) : timeout_(timeout), rank_(rank), what_(what) {}
  // Sleeps a little (Backoff); aborts the job past the deadline.
  void pause() {
    backoff_.pause();
    double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    if (waited > timeout_) {
      std::fprintf(stderr, "vslcuts: error: rank %d waited %.0f s for %s; a rank has hung or died, ending the job\n",
                   rank_, waited, what_);
      MPI_Abort(MPI_COMM_WORLD, 1);
      std::abort();
    }
  }

 private:
  double timeout_;
  int rank_;
  const char* what_;
  Backoff backoff_;
  std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
};

class MpiProcessGroup : public ProcessGroup {
 public:
  MpiProcessGroup() {
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }

  void wait(MPI_Request* req, const char* what) {
    Waiter w(timeoutSeconds, rank_, what);
    for (int flag = 0;;) {
      MPI_Test(req, &flag, MPI_STATUS_IGNORE);
      if (flag) return;
      w.pause();
    }
  }

  std::vector<std::string> allgather(const std::string& mine) override {
    if (mine.size() > size_t(INT_MAX))
      abort("a message of " + std::to_string(mine.size()) + " bytes is over MPI's 2 GiB limit", 1);
    uint64_t n = mine.size();
    std::vector<uint64_t> sizes(size_);
    MPI_Request req;
    MPI_Iallgather(&n, 1, MPI_UINT64_T, sizes.data(), 1, MPI_UINT64_T, MPI_COMM_WORLD, &req);
    wait(&req, "the other ranks (all-gather of sizes)");
    std::vector<int> counts(size_), displs(size_);
    uint64_t total = 0;
    for (int r = 0; r < size_; ++r) {
      displs[r] = int(total);
      counts[r] = int(sizes[r]);
      total += sizes[r];
    }
    if (total > uint64_t(INT_MAX))
      abort("an all-gather of " + std::to_string(total) + " bytes is over MPI's 2 GiB limit", 1);
    std::string all(total, '\0');
    MPI_Iallgatherv(mine.data(), int(n), MPI_BYTE, &all[0], counts.data(), displs.data(), MPI_BYTE, MPI_COMM_WORLD,
                    &req);
    wait(&req, "the other ranks (all-gather)");
    bytesSent += n * uint64_t(size_ - 1);
    std::vector<std::string> out(size_);
    for (int r = 0; r < size_; ++r) out[r] = all.substr(size_t(displs[r]), size_t(counts[r]));
    return out;
  }

  std::string broadcast(const std::string& bytes, int root) override {
    uint64_t n = bytes.size();
    MPI_Request req;
    MPI_Ibcast(&n, 1, MPI_UINT64_T, root, MPI_COMM_WORLD, &req);
    wait(&req, "the other ranks (broadcast)");
    if (n > uint64_t(INT_MAX)) abort("a broadcast of " + std::to_string(n) + " bytes is over MPI's 2 GiB limit", 1);
    std::string out = rank_ == root ? bytes : std::string(n, '\0');
    MPI_Ibcast(&out[0], int(n), MPI_BYTE, root, MPI_COMM_WORLD, &req);
    wait(&req, "the other ranks (broadcast)");
    if (rank_ == root) bytesSent += n * uint64_t(size_ - 1);
    return out;
  }

  void send(int to, int tag, const std::string& bytes) override {
    if (bytes.size() > size_t(INT_MAX))
      abort("a message of " + std::to_string(bytes.size()) + " bytes is over MPI's 2 GiB limit", 1);
    MPI_Request req;
    MPI_Isend(bytes.data(), int(bytes.size()), MPI_BYTE, to, tag, MPI_COMM_WORLD, &req);
    wait(&req, "a receiver");
    bytesSent += bytes.size();
  }

  int probe(int tag) override {
    int flag = 0;
    MPI_Status st;
    MPI_Iprobe(MPI_ANY_SOURCE, tag, MPI_COMM_WORLD, &flag, &st);
    return flag ? st.MPI_SOURCE : -1;
  }

  std::string recv(int from, int tag, const char* waitingFor) override {
    Waiter w(timeoutSeconds, rank_, waitingFor);
    MPI_Status st;
    for (int flag = 0;;) {
      MPI_Iprobe(from, tag, MPI_COMM_WORLD, &flag, &st);
      if (flag) break;
      w.pause();
    }
    int n = 0;
    MPI_Get_count(&st, MPI_BYTE, &n);
    std::string out(size_t(n), '\0');
    MPI_Recv(&out[0], n, MPI_BYTE, st.MPI_SOURCE, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    return out;
  }

  [[noreturn]] void abort(const std::string& message, int code) override {
    std::fprintf(stderr, "vslcuts: error: rank %d: %s; ending the job\n", rank_, message.c_str());
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, code);
    std::abort();
  }

 private:
  int rank_ = 0, size_ = 1;
};

std::unique_ptr<MpiProcessGroup>& instance() {
  static std::unique_ptr<MpiProcessGroup> c;
  return c;
}
bool& initialised() {
  static bool b = false;
  return b;
}

// Started by a launcher: Open MPI's mpirun, PMI/PMIx (MPICH, srun).
bool launched() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

}  // namespace

ProcessGroup* startProcessGroup(int* argc, char*** argv) {
  if (initialised()) return instance().get();
  if (!launched()) return nullptr;  // a plain run: no MPI at all (no singleton start-up)
  int provided = 0;
  // Serialized: rank 0 talks to the others from one coordinating thread at a time.
  MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided);
  initialised() = true;
  if (provided < MPI_THREAD_SERIALIZED) {
    std::fprintf(stderr, "vslcuts: error: this MPI library does not support MPI_THREAD_SERIALIZED\n");
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  auto c = std::make_unique<MpiProcessGroup>();
  if (c->size() > 1) instance() = std::move(c);
  return instance().get();
}

void finalizeProcessGroup() {
  if (!initialised()) return;
  if (instance()) {
    // A rank that is done waits here, asleep, for the others (rank 0 may still be timing a
    // study run): Open MPI's MPI_Finalize would wait for them spinning on a core. No deadline:
    // the others' work may take as long as it takes; a dead rank ends the job through mpirun.
    MPI_Request req;
    MPI_Ibarrier(MPI_COMM_WORLD, &req);
    Backoff backoff;
    for (int flag = 0;;) {
      MPI_Test(&req, &flag, MPI_STATUS_IGNORE);
      if (flag) break;
      backoff.pause();
    }
  }
  instance().reset();
  MPI_Finalize();
  initialised() = false;
}

bool mpiSupport() { return true; }

}  // namespace vslcuts
