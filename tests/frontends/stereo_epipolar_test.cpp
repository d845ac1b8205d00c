// Moving a 2D left-right match onto its epipolar curve, on the D455 rig's
// calibration (distortion included): exact matches stay, a slide along an
// oblique edge comes back to where the edge meets the curve, and an edge
// along the curve says it measures no disparity.
#include "frontends/stereo_epipolar.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "core/calibration.hpp"

namespace fmc {
namespace {

struct Rig {
  CameraChain chain =
      read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
  CameraModel left{chain.cameras[0]}, right{chain.cameras[1]};
  Pose T_right_left = chain.cameras[1].T_cam_imu * chain.cameras[0].T_cam_imu.inverse();
  // The right pixel of the point at `depth` (left camera z) on the ray of left_px.
  Eigen::Vector2d right_pixel(const Eigen::Vector2d& left_px, double depth) const {
    const Eigen::Vector3d ray = left.ray(left_px);
    return *right.project(T_right_left * (ray * (depth / ray.z())));
  }
};

// The structure tensor of a straight edge whose gradient is along `normal`
// (strength 1), with a trace of texture across it.
Eigen::Matrix2d edge_tensor(const Eigen::Vector2d& normal, double weak = 0.0) {
  const Eigen::Vector2d n = normal.normalized();
  const Eigen::Vector2d along(-n.y(), n.x());
  return n * n.transpose() + weak * along * along.transpose();
}

TEST(EpipolarCurve, ExactMatchesStayAndGiveTheirDepth) {
  const Rig rig;
  for (const Eigen::Vector2d& left_px :
       {Eigen::Vector2d(424, 240), Eigen::Vector2d(40, 30), Eigen::Vector2d(800, 450)}) {
    for (const double depth : {0.8, 5.0, 40.0, 300.0}) {
      const Eigen::Vector2d right_px = rig.right_pixel(left_px, depth);
      const auto m = snap_to_epipolar_curve(rig.left, rig.right, rig.T_right_left, left_px,
                                            right_px, Eigen::Matrix2d::Identity());
      ASSERT_TRUE(m.has_value()) << left_px.transpose() << " " << depth;
      EXPECT_LT(m->moved_px, 1e-6) << left_px.transpose() << " " << depth;
      EXPECT_NEAR(m->inverse_depth, 1.0 / depth, 1e-8);
      EXPECT_NEAR(m->information_ratio, 1.0, 1e-9);  // isotropic: every direction alike
    }
  }
}

TEST(EpipolarCurve, ASlideAlongAnObliqueEdgeComesBack) {
  const Rig rig;
  const Eigen::Vector2d left_px(300, 350);
  const double depth = 30.0;  // disparity ~1.4 px: a 0.7 px slide halves the depth
  const Eigen::Vector2d truth = rig.right_pixel(left_px, depth);
  for (const double angle_deg : {20.0, 45.0, 70.0}) {
    const double a = angle_deg * M_PI / 180.0;
    const Eigen::Vector2d along(std::cos(a), std::sin(a));  // the edge's direction
    const Eigen::Vector2d normal(-along.y(), along.x());
    const Eigen::Vector2d slid = truth + 0.7 * along;
    const auto m = snap_to_epipolar_curve(rig.left, rig.right, rig.T_right_left, left_px, slid,
                                          edge_tensor(normal));
    ASSERT_TRUE(m.has_value()) << angle_deg;
    // Back to the truth to within what the metric's small isotropic part
    // (1e-3 of the edge's strength) leaves of the slide.
    EXPECT_LT((m->right_px - truth).norm(), 0.02) << angle_deg;
    EXPECT_NEAR(1.0 / m->inverse_depth, depth, 0.03 * depth) << angle_deg;
    // The information along the near-horizontal curve: sin^2 of the edge's angle.
    EXPECT_NEAR(m->information_ratio, std::pow(std::sin(a), 2), 0.01) << angle_deg;
  }
}

TEST(EpipolarCurve, AnEdgeAlongTheCurveMeasuresNoDisparityAndAWrongSideFails) {
  const Rig rig;
  const Eigen::Vector2d left_px(424, 240);
  const Eigen::Vector2d truth = rig.right_pixel(left_px, 10.0);
  // A horizontal edge (gradient along y): the curve runs along it.
  const auto m = snap_to_epipolar_curve(rig.left, rig.right, rig.T_right_left, left_px, truth,
                                        edge_tensor({0.0, 1.0}));
  ASSERT_TRUE(m.has_value());
  EXPECT_LT(m->information_ratio, 0.01);
  // A right match 3 px right of the infinite-depth point lies behind infinity.
  const Eigen::Vector2d beyond = rig.right_pixel(left_px, 1e9) + Eigen::Vector2d(3.0, 0.0);
  EXPECT_FALSE(snap_to_epipolar_curve(rig.left, rig.right, rig.T_right_left, left_px, beyond,
                                      Eigen::Matrix2d::Identity())
                   .has_value());
}

}  // namespace
}  // namespace fmc
