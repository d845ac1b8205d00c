// The message of the fmc::Error a callable throws, or "(no error)".
#pragma once

#include <functional>
#include <string>

#include "core/error.hpp"

namespace fmc::test {

inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace fmc::test
