// A scratch path private to this test process. ctest runs each test in its own
// process, several at once (-j), so fixed names under /tmp would race.
//
// Every path made here is removed when the test program ends, unless a test
// failed (its files are kept for a look, and their prefix is printed) or
// FMC_KEEP_TEST_FILES is set.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <system_error>

namespace fmc::test {

inline std::string temp_prefix() { return "fmc_" + std::to_string(::getpid()) + "_"; }

class TempPathCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    namespace fs = std::filesystem;
    const std::string dir = ::testing::TempDir();
    const std::string prefix = temp_prefix();
    if (std::getenv("FMC_KEEP_TEST_FILES") != nullptr) return;
    if (!::testing::UnitTest::GetInstance()->Passed()) {
      std::cerr << "test files kept for a look: " << dir << prefix << "*\n";
      return;
    }
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      if (it->path().filename().string().rfind(prefix, 0) != 0) continue;
      std::error_code ignored;
      fs::remove_all(it->path(), ignored);
    }
  }
};

// gtest owns registered environments; one per test program.
inline ::testing::Environment* const temp_path_cleanup =
    ::testing::AddGlobalTestEnvironment(new TempPathCleanup);

inline std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + temp_prefix() + name;
}

}  // namespace fmc::test
