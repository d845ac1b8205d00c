#include "sim/ray_box.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace fmc {
namespace {

// The renderer's pixels stay the same only if the SSE2 slab test answers as
// the scalar loop does, to the bit: on ordinary rays, and on the special ones
// a rendered image does meet, a direction component of exactly zero (inverse
// +-inf) with the origin on that slab's plane (0 * inf = NaN) or off it.
#if defined(__SSE2__)
struct Answer {
  bool hit = false;
  double t = 0.0;
  int axis = -9;
  double sign = 0.0;
};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

TEST(RayEntersBox, Sse2AnswersAsTheScalarLoopToTheBitNaNsIncluded) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> coordinate(-5.0, 5.0), unit(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 9);
  const double inf = std::numeric_limits<double>::infinity();
  int hits = 0, special = 0, checked = 0;
  for (int trial = 0; trial < 200000; ++trial) {
    double lo[3], hi[3];
    Eigen::Vector3d inv;
    for (int i = 0; i < 3; ++i) {
      const double a = coordinate(rng), b = coordinate(rng);
      lo[i] = std::min(a, b);
      hi[i] = std::max(a, b);
      // Some slabs on a grid, so the origin lies on their planes (lo or hi 0).
      if (pick(rng) == 0) lo[i] = 0.0;
      if (pick(rng) == 0) hi[i] = 0.0;
      if (lo[i] > hi[i]) std::swap(lo[i], hi[i]);
      double d = unit(rng);
      if (pick(rng) == 0) d = pick(rng) < 5 ? 0.0 : -0.0;  // axis-parallel rays
      inv[i] = 1.0 / d;                                    // +-inf for a zero component
      special += std::isinf(inv[i]) ? 1 : 0;
    }
    const double t_max = pick(rng) < 3 ? inf : 10.0 * std::abs(unit(rng));
    Answer scalar, sse2;
    scalar.hit = ray_enters_box_scalar(lo, hi, inv, t_max, &scalar.t, &scalar.axis, &scalar.sign);
    sse2.hit = ray_enters_box_sse2(lo, hi, inv, t_max, &sse2.t, &sse2.axis, &sse2.sign);
    ASSERT_EQ(scalar.hit, sse2.hit) << "trial " << trial;
    ++checked;
    if (!scalar.hit) continue;
    ++hits;
    ASSERT_TRUE(same_bits(scalar.t, sse2.t))
        << "trial " << trial << ": " << scalar.t << " vs " << sse2.t;
    ASSERT_EQ(scalar.axis, sse2.axis) << "trial " << trial;
    ASSERT_TRUE(same_bits(scalar.sign, sse2.sign)) << "trial " << trial;
  }
  // Both outcomes and the special rays were exercised, not only misses.
  EXPECT_GT(hits, 10000);
  EXPECT_LT(hits, checked - 10000);
  EXPECT_GT(special, 20000);
}
#endif

// The reference itself: a ray along +x from the origin enters the unit box
// ahead through its -x face at t = 2, misses it when t_max is short, and
// reports nothing from inside.
TEST(RayEntersBox, EntersThroughTheNearFace) {
  const double lo[3] = {2.0, -0.5, -0.5}, hi[3] = {3.0, 0.5, 0.5};
  const Eigen::Vector3d inv(1.0 / 1.0, 1.0 / 0.0, 1.0 / 0.0);
  double t = 0.0, sign = 0.0;
  int axis = -1;
  ASSERT_TRUE(ray_enters_box(lo, hi, inv, 100.0, &t, &axis, &sign));
  EXPECT_EQ(t, 2.0);
  EXPECT_EQ(axis, 0);
  EXPECT_EQ(sign, -1.0);  // the face's outward normal points back at the ray
  EXPECT_FALSE(ray_enters_box(lo, hi, inv, 1.5, &t, &axis, &sign));
  const double around_lo[3] = {-1.0, -1.0, -1.0}, around_hi[3] = {1.0, 1.0, 1.0};
  EXPECT_FALSE(ray_enters_box(around_lo, around_hi, inv, 100.0, &t, &axis, &sign));
  const Eigen::Vector3d backwards(-1.0, 1.0 / 0.0, 1.0 / 0.0);
  EXPECT_FALSE(ray_enters_box(lo, hi, backwards, 100.0, &t, &axis, &sign));
}

}  // namespace
}  // namespace fmc
