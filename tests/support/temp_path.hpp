// A scratch path private to this test process. ctest runs each test in its own
// process, several at once (-j), so fixed names under /tmp would race.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <string>

namespace fmc::test {

inline std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "fmc_" + std::to_string(::getpid()) + "_" + name;
}

}  // namespace fmc::test
