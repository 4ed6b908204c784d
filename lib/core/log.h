// Warnings and info lines on stderr; a Log sink keeps them countable for --stats and tests.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace vslcuts {

struct Log {
  bool quiet = false;
  bool silent = false;  // warnings are kept but not printed (the other ranks of an MPI job)
  std::vector<std::string> warnings;
  void warn(const std::string& msg);
  void info(const std::string& msg) const;
};

}  // namespace vslcuts
