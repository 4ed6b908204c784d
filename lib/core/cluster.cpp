#include "core/cluster.h"

#include "core/interrupt.h"

#include <cstring>
#include <new>
#include <stdexcept>

namespace vslcuts {

std::string Cluster::agree(const std::string& error) {
  std::vector<std::string> all = allgather(error);
  for (size_t r = 0; r < all.size(); ++r)
    if (!all[r].empty()) return "rank " + std::to_string(r) + ": " + all[r];
  return "";
}

void onEveryRank(Cluster* cluster, const std::function<void()>& phase) {
  std::string err;
  try {
    phase();
  } catch (const Interrupted&) {
    throw;
  } catch (const std::bad_alloc&) {
    if (!cluster) throw;
    err = "out of memory (std::bad_alloc)";
  } catch (const std::exception& e) {
    if (!cluster) throw;
    err = e.what();
  }
  if (cluster) {
    std::string first = cluster->agree(err);
    if (!first.empty()) throw AgreedError(first);
  }
}

void Unpacker::getBytes(void* data, size_t n) {
  if (n > bytes_.size() - pos_) throw std::runtime_error("malformed cluster message (too short)");
  std::memcpy(data, bytes_.data() + pos_, n);
  pos_ += n;
}

#ifndef VSLCUTS_HAVE_MPI
Cluster* startCluster(int*, char***) { return nullptr; }
void finalizeCluster() {}
bool clusterSupport() { return false; }
#endif

}  // namespace vslcuts
