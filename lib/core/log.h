// Warnings and info lines on stderr; a Log sink keeps them countable for --stats and tests.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace vslcuts {

struct Log {
  bool quiet = false;
  std::vector<std::string> warnings;
  void warn(const std::string& msg);
  void info(const std::string& msg) const;
};

}  // namespace vslcuts
