// Errors that reach the user: one line naming the file (or option) and the problem.
#pragma once

#include <stdexcept>
#include <string>

namespace vslcuts {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bad input data; `where` is a file name or an option.
class InputError : public Error {
 public:
  InputError(const std::string& where, const std::string& what) : Error(where + ": " + what) {}
};

}  // namespace vslcuts
