#include "core/order_statistic.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

namespace fmc {
namespace {

float nth_element_value(std::vector<float> values, const std::size_t k) {
  std::nth_element(values.begin(), values.begin() + static_cast<long>(k), values.end());
  return values[k];
}

TEST(KthSmallest, EqualsNthElementOnEveryRankOfMixedArrays) {
  std::mt19937 rng(7);
  std::normal_distribution<float> spread(0.0f, 1.0f);
  std::uniform_int_distribution<int> small(-3, 3);
  for (int trial = 0; trial < 40; ++trial) {
    const std::size_t n = 1 + static_cast<std::size_t>(trial) * 37;
    std::vector<float> values(n);
    for (float& v : values) {
      // Corner responses: many near-equal small values, a few large, a
      // rounding's negatives; ties and exact zeros of both signs.
      switch (trial % 4) {
        case 0:
          v = spread(rng) * 1e-6f;
          break;
        case 1:
          v = static_cast<float>(small(rng));
          break;
        case 2:
          v = std::exp(4.0f * spread(rng)) - 0.01f;
          break;
        default:
          v = small(rng) == 0 ? -0.0f : (small(rng) > 0 ? 0.0f : spread(rng));
          break;
      }
    }
    const std::vector<float> before = values;
    for (std::size_t k = 0; k < n; ++k)
      ASSERT_EQ(kth_smallest(values.data(), n, k), nth_element_value(values, k))
          << "n " << n << " k " << k;
    EXPECT_EQ(values, before);
  }
}

TEST(KthSmallest, HandlesTheExtremesAndRefusesARankOutOfRange) {
  const std::vector<float> values{
      std::numeric_limits<float>::max(), -std::numeric_limits<float>::max(),
      std::numeric_limits<float>::denorm_min(), -std::numeric_limits<float>::infinity(), 1.0f};
  EXPECT_EQ(kth_smallest(values.data(), values.size(), 0), -std::numeric_limits<float>::infinity());
  EXPECT_EQ(kth_smallest(values.data(), values.size(), 2),
            std::numeric_limits<float>::denorm_min());
  EXPECT_EQ(kth_smallest(values.data(), values.size(), 4), std::numeric_limits<float>::max());
  EXPECT_THROW(kth_smallest(values.data(), values.size(), 5), std::invalid_argument);
}

}  // namespace
}  // namespace fmc
