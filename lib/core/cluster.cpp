#include "core/cluster.h"

#include <cstring>
#include <stdexcept>

namespace vslcuts {

std::string Cluster::agree(const std::string& error) {
  std::vector<std::string> all = allgather(error);
  for (size_t r = 0; r < all.size(); ++r)
    if (!all[r].empty()) return "rank " + std::to_string(r) + ": " + all[r];
  return "";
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
