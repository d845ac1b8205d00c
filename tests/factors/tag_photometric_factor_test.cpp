// The photometric tag residual: the box-filtered pattern is the white area
// fraction, its Jacobians match central differences through the pose
// manifold, and a solve over a tag's pixels pulls a perturbed pose back.
#include "factors/tag_photometric_factor.hpp"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <random>

#include "core/pose_manifold.hpp"
#include "core/so3.hpp"
#include "tests/support/jacobian_checker.hpp"

namespace fmc {
namespace {

constexpr double kTagSize = 0.16;  // black square, m (cell 20 mm)

// A tag-like pattern: a white border, a black square, random inner cells.
std::shared_ptr<const TagPattern> random_pattern(unsigned seed) {
  auto p = std::make_shared<TagPattern>();
  p->cells = 10;
  p->white.assign(100, 1);
  std::mt19937 rng(seed);
  for (int r = 1; r < 9; ++r) {
    for (int c = 1; c < 9; ++c) {
      const bool border = r == 1 || r == 8 || c == 1 || c == 8;
      p->white[static_cast<std::size_t>(r * 10 + c)] = border ? 0 : (rng() & 1u);
    }
  }
  return p;
}

TEST(TagPattern, BoxFilteredIsTheWhiteAreaFraction) {
  const auto pattern = random_pattern(3);
  const double cell = kTagSize / 8.0, half = 5.0 * cell;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> at(-0.09, 0.09), width(0.002, 0.03);
  int informative = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const double x = at(rng), y = at(rng), hx = width(rng), hy = width(rng);
    // Brute force: the box sampled on a 400 x 400 grid of cell lookups.
    const int n = 400;
    int white = 0;
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const double px = x - hx + (i + 0.5) * 2.0 * hx / n;
        const double py = y - hy + (j + 0.5) * 2.0 * hy / n;
        const int col = static_cast<int>(std::floor((px + half) / cell));
        const int row = static_cast<int>(std::floor((half - py) / cell));
        const bool inside = col >= 0 && row >= 0 && col < 10 && row < 10;
        white += !inside || pattern->is_white(row, col);
      }
    }
    // Grid sampling resolves a cell edge to 1/n of the box: error <= 2/n per axis.
    Eigen::Vector2d gradient;
    EXPECT_NEAR(pattern->box_filtered(x, y, hx, hy, kTagSize, &gradient), white / double(n * n),
                4.0 / n);
    // The gradient against central differences (exact where no box edge
    // crosses a cell edge within the step).
    const double h = 1e-8;
    const double dx = (pattern->box_filtered(x + h, y, hx, hy, kTagSize) -
                       pattern->box_filtered(x - h, y, hx, hy, kTagSize)) /
                      (2 * h);
    const double dy = (pattern->box_filtered(x, y + h, hx, hy, kTagSize) -
                       pattern->box_filtered(x, y - h, hx, hy, kTagSize)) /
                      (2 * h);
    EXPECT_NEAR(gradient.x(), dx, 1e-5 / hy);
    EXPECT_NEAR(gradient.y(), dy, 1e-5 / hx);
    informative += gradient.norm() > 1.0;
  }
  EXPECT_GT(informative, 10);  // boxes on edges, where the gradient is not zero
}

struct Scene {
  Pose T_world_body, T_world_tag, T_cam_body;
  std::vector<TagPixelSample> pixels;
  std::shared_ptr<const TagPattern> pattern = random_pattern(11);
  double black = 20.0, contrast = 180.0;
};

// A camera 1.5 m in front of the tag at 25 deg, one sample per pixel of a
// 430 px focal length camera (footprint ~3.5 mm, a sixth of a cell), with
// the brightness predicted by the model itself.
Scene make_scene() {
  Scene s;
  s.T_world_tag =
      Pose({2.0, 1.0, 1.2}, Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())));
  s.T_cam_body = Pose({0.05, -0.01, 0.02},
                      Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX())));
  // Camera looking at the tag (tag z towards the camera), from 1.5 m, 25 deg off.
  const Eigen::Matrix3d R_tag_cam = (Eigen::AngleAxisd(0.44, Eigen::Vector3d::UnitY()) *
                                     Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()))
                                        .toRotationMatrix();
  const Eigen::Vector3d p_tag_cam = R_tag_cam * Eigen::Vector3d(0.01, -0.02, -1.5);
  const Pose T_tag_cam(p_tag_cam, Eigen::Quaterniond(R_tag_cam));
  s.T_world_body = s.T_world_tag * T_tag_cam * s.T_cam_body;
  const double f = 430.0, step = 1.0 / f;
  for (double ny = -0.1; ny <= 0.1; ny += step) {
    for (double nx = -0.1; nx <= 0.1; nx += step) {
      TagPixelSample p;
      p.ray_cam = Eigen::Vector3d(nx, ny, 1.0);
      const Eigen::Vector3d d = T_tag_cam.q * p.ray_cam;
      const double t = -T_tag_cam.p.z() / d.z();
      const Eigen::Vector3d x = T_tag_cam.p + t * d;
      if (std::abs(x.x()) > 0.09 || std::abs(x.y()) > 0.09) continue;
      p.half_footprint_x_m = p.half_footprint_y_m = 0.5 * t * step;
      p.intensity_dn =
          s.black + s.contrast * s.pattern->box_filtered(x.x(), x.y(), p.half_footprint_x_m,
                                                         p.half_footprint_y_m, kTagSize);
      s.pixels.push_back(p);
    }
  }
  return s;
}

TEST(TagPhotometricFactor, JacobiansMatchCentralDifferencesThroughManifolds) {
  const Scene s = make_scene();
  ASSERT_GT(s.pixels.size(), 1000u);
  PoseManifold manifold;
  double pose[7];
  pose_to_parameters(s.T_world_body, pose);
  double response[2] = {s.black + 3.0, s.contrast - 10.0};
  int informative = 0;
  for (std::size_t i = 0; i < s.pixels.size(); i += 7) {
    const TagPhotometricCost cost(s.pixels[i], s.pattern, kTagSize, s.T_world_tag, s.T_cam_body,
                                  2.0);
    const auto c = test::compare_jacobians(cost, {pose, response}, {&manifold, nullptr}, 1e-7);
    // Analytic against central differences: the model is piecewise bilinear,
    // so differences are exact to rounding unless a box edge crosses a cell
    // edge within the step (1e-7 moves the footprint by < 1e-5 of a cell).
    EXPECT_LT(c.max_abs_error, 1e-5 * std::max(1.0, c.max_entry)) << "pixel " << i;
    informative += c.max_entry > 100.0;  // on an edge: dI/dpose is large
  }
  EXPECT_GT(informative, 20);  // the comparison covered edge pixels, not only flat ones
}

TEST(TagPhotometricFactor, SolvePullsPerturbedPoseBackToTruth) {
  const Scene s = make_scene();
  PoseManifold manifold;
  double pose[7];
  const Vector6d delta = (Vector6d() << 0.01, -0.008, 0.012, 0.006, -0.008, 0.004).finished();
  pose_to_parameters(boxplus(s.T_world_body, delta), pose);
  double response[2] = {s.black + 10.0, s.contrast * 0.8};
  ceres::Problem::Options options;
  options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(options);
  problem.AddParameterBlock(pose, 7, &manifold);
  for (const auto& p : s.pixels)
    problem.AddResidualBlock(
        new TagPhotometricCost(p, s.pattern, kTagSize, s.T_world_tag, s.T_cam_body, 2.0), nullptr,
        pose, response);
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = 50;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  const Vector6d error = boxminus(pose_from_parameters(pose), s.T_world_body);
  // Noise-free data from the model itself: the truth is the exact minimum.
  EXPECT_LT(error.head<3>().norm(), 1e-6) << summary.BriefReport();
  EXPECT_LT(error.tail<3>().norm(), 1e-6);
  EXPECT_NEAR(response[0], s.black, 1e-4);
  EXPECT_NEAR(response[1], s.contrast, 1e-4);
}

}  // namespace
}  // namespace fmc
