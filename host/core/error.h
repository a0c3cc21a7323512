// Errors inside the library: thrown as clpt::Error, turned into a clpt_status and a per-handle
// message at the C API boundary (host/api). Messages name what failed and why, in one line.
#pragma once
#include <stdexcept>
#include <string>

#include "clpt/clpt.h"

namespace clpt {

class Error : public std::runtime_error {
 public:
  Error(clpt_status status, const std::string& message)
      : std::runtime_error(message), status_(status) {}
  clpt_status status() const { return status_; }

 private:
  clpt_status status_;
};

[[noreturn]] inline void fail(clpt_status status, const std::string& message) {
  throw Error(status, message);
}

}  // namespace clpt
