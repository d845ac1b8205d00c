// PnP with RANSAC: the true pose from noisy observations with 30 % outliers.
#include "frontends/pnp.hpp"

#include <gtest/gtest.h>

#include <random>

#include "core/so3.hpp"

namespace fmc {
namespace {

TEST(Pnp, TruePoseDespiteOutliers) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(3.0, 12.0);
  const Pose T_cam_world(Eigen::Vector3d(0.3, -0.2, 1.0), exp_so3(Eigen::Vector3d(0.1, -0.3, 0.2)));
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> observed;
  int outliers = 0;
  for (int i = 0; i < 100; ++i) {
    const double z = depth(rng);
    const Eigen::Vector3d p_cam(0.6 * u(rng) * z, 0.4 * u(rng) * z, z);
    points.push_back(T_cam_world.inverse() * p_cam);
    Eigen::Vector2d x = p_cam.head<2>() / z + Eigen::Vector2d(n(rng), n(rng)) * (0.3 / 430.0);
    if (i % 10 < 3) {  // 30 % wrong matches
      x = Eigen::Vector2d(0.6 * u(rng), 0.4 * u(rng));
      ++outliers;
    }
    observed.push_back(x);
  }
  const auto result = solve_pnp_ransac(points, observed, 2.0 / 430.0, 7);
  ASSERT_TRUE(result.has_value());
  const Vector6d error = boxminus(result->T_cam_world, T_cam_world);
  // 70 points of 0.3 px noise at 3-12 m: millimetres and tenths of a milliradian.
  EXPECT_LT(error.head<3>().norm(), 0.01);
  EXPECT_LT(error.tail<3>().norm(), 1e-3);
  EXPECT_GE(static_cast<int>(result->inliers.size()), 100 - outliers - 2);
  EXPECT_LE(static_cast<int>(result->inliers.size()), 100 - outliers + 2);
  // Too few points: no answer rather than a wrong one.
  EXPECT_FALSE(solve_pnp_ransac({points.begin(), points.begin() + 5},
                                {observed.begin(), observed.begin() + 5}, 0.005, 7)
                   .has_value());
}

}  // namespace
}  // namespace fmc
