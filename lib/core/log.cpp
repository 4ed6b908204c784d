#include "core/log.h"

#include <cstdio>

namespace vslcuts {

void Log::warn(const std::string& msg) {
  warnings.push_back(msg);
  if (!silent) std::fprintf(stderr, "warning: %s\n", msg.c_str());
}

void Log::info(const std::string& msg) const {
  if (!quiet) std::fprintf(stderr, "%s\n", msg.c_str());
}

}  // namespace vslcuts
