// Stereo triangulation at the D455's 95 mm baseline: depth error as the
// disparity noise predicts, and the checks reject what is not a landmark.
#include "frontends/triangulation.hpp"

#include <gtest/gtest.h>

#include <random>

namespace fmc {
namespace {

TEST(StereoTriangulation, DepthToTheDisparityNoise) {
  const Pose T_right_left(Eigen::Vector3d(-0.095, 0.0, 0.0), Eigen::Quaterniond::Identity());
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0.0, 0.2 / 430.0);  // 0.2 px
  for (const double depth : {1.0, 4.0, 10.0}) {
    double sum_sq = 0.0;
    constexpr int kTrials = 500;
    for (int i = 0; i < kTrials; ++i) {
      const Eigen::Vector3d p(0.3, -0.2, depth);
      const Eigen::Vector3d q = T_right_left * p;
      const auto x =
          triangulate_stereo(p.head<2>() / p.z() + Eigen::Vector2d(n(rng), n(rng)),
                             q.head<2>() / q.z() + Eigen::Vector2d(n(rng), n(rng)), T_right_left);
      ASSERT_TRUE(x.has_value()) << depth;
      sum_sq += (x->z() - depth) * (x->z() - depth);
    }
    // sigma_z = z^2 / (f b) sigma_disparity, sigma_disparity = sqrt(2) 0.2 px.
    const double predicted = depth * depth / (430.0 * 0.095) * std::sqrt(2.0) * 0.2;
    EXPECT_NEAR(std::sqrt(sum_sq / kTrials) / predicted, 1.0, 0.2) << depth;
  }
  // Behind the cameras, and a right observation that cannot be this point.
  EXPECT_FALSE(triangulate_stereo({0.1, 0.0}, {0.2, 0.0}, T_right_left).has_value());
  EXPECT_FALSE(triangulate_stereo({0.1, 0.0}, {0.05, 0.1}, T_right_left).has_value());
}

}  // namespace
}  // namespace fmc
