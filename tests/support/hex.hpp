// Bytes written as hex digits in a test (a fuzzer's crash input kept as a
// regression case).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace fmc::test {

inline std::vector<std::uint8_t> bytes_from_hex(const std::string& hex) {
  std::vector<std::uint8_t> bytes;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2)
    bytes.push_back(static_cast<std::uint8_t>(std::stoi(hex.substr(i, 2), nullptr, 16)));
  return bytes;
}

}  // namespace fmc::test
