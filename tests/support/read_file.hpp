// A test's whole-file read: the bytes of `path` (empty when it cannot be read).
#pragma once

#include <fstream>
#include <sstream>
#include <string>

namespace fmc::test {

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace fmc::test
