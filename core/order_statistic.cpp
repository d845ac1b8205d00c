#include "core/order_statistic.hpp"

#include <array>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace fmc {
namespace {

// Unsigned keys in the floats' order: negatives flipped whole, positives with
// the sign bit set.
std::uint32_t key_of(const float x) {
  std::uint32_t u = 0;
  std::memcpy(&u, &x, sizeof u);
  return (u & 0x80000000u) != 0 ? ~u : (u | 0x80000000u);
}

float value_of(const std::uint32_t key) {
  const std::uint32_t u = (key & 0x80000000u) != 0 ? (key & 0x7fffffffu) : ~key;
  float x = 0.0f;
  std::memcpy(&x, &u, sizeof x);
  return x;
}

}  // namespace

float kth_smallest(const float* values, const std::size_t n, std::size_t k) {
  if (k >= n) throw std::invalid_argument("kth_smallest: k is not below the number of values");
  thread_local std::vector<std::uint32_t> keys;
  keys.resize(n);
  for (std::size_t i = 0; i < n; ++i) keys[i] = key_of(values[i]);
  std::size_t m = n;
  std::uint32_t prefix = 0;
  // Four 8-bit digits, most significant first; after each, the keys in the
  // digit's bucket that holds the k-th are kept (written always, the end
  // advanced by the test) and k becomes its rank among them.
  for (int shift = 24; shift >= 0; shift -= 8) {
    std::array<std::uint32_t, 256> count{};
    for (std::size_t i = 0; i < m; ++i) ++count[(keys[i] >> shift) & 0xffu];
    std::uint32_t digit = 0;
    while (k >= count[digit]) k -= count[digit++];
    prefix |= digit << shift;
    if (shift == 0) break;
    std::size_t kept = 0;
    for (std::size_t i = 0; i < m; ++i) {
      keys[kept] = keys[i];
      kept += ((keys[i] >> shift) & 0xffu) == digit;
    }
    m = kept;
  }
  return value_of(prefix);
}

}  // namespace fmc
