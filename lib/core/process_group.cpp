#include "core/process_group.h"

#include <cstring>
#include <new>
#include <stdexcept>

#include "core/interrupt.h"

namespace vslcuts {

std::string ProcessGroup::agree(const std::string& error) {
  std::vector<std::string> all = allgather(error);
  for (size_t r = 0; r < all.size(); ++r)
    if (!all[r].empty()) return "rank " + std::to_string(r) + ": " + all[r];
  return "";
}

void onEveryRank(ProcessGroup* processes, const std::function<void()>& phase) {
  std::string err;
  try {
    phase();
  } catch (const Interrupted&) {
    throw;
  } catch (const std::bad_alloc&) {
    if (!processes) throw;
    err = "out of memory (std::bad_alloc)";
  } catch (const std::exception& e) {
    if (!processes) throw;
    err = e.what();
  }
  if (processes) {
    std::string first = processes->agree(err);
    if (!first.empty()) throw AgreedError(first);
  }
}

void Unpacker::getBytes(void* data, size_t n) {
  if (n > bytes_.size() - pos_) throw std::runtime_error("malformed message between ranks (too short)");
  std::memcpy(data, bytes_.data() + pos_, n);
  pos_ += n;
}

#ifndef VSLCUTS_HAVE_MPI
ProcessGroup* startProcessGroup(int*, char***) { return nullptr; }
void finalizeProcessGroup() {}
bool mpiSupport() { return false; }
#endif

}  // namespace vslcuts
