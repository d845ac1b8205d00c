// The photometric tag residual: the box-filtered pattern is the white area
// fraction, its Jacobians match central differences through the pose
// manifold, and a solve over a tag's pixels pulls a perturbed pose back.
#include "factors/tag_photometric_factor.hpp"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <array>
#include <random>
#include <string>

#include "core/pose_manifold.hpp"
#include "core/so3.hpp"
#include "tests/support/jacobian_checker.hpp"
#include "tests/support/tag_pixels.hpp"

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
  s.pixels =
      test::rendered_tag_pixels(T_tag_cam, *s.pattern, kTagSize, s.black, s.contrast, 1.0 / 430.0);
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

// Solves for the pose and response from a perturbed start with the residuals
// `add_residuals(problem, pose, response)` adds; the pose's error in its tangent.
struct Solution {
  Vector6d error;
  std::array<double, 2> response;
  std::string report;
};
template <typename AddResiduals>
Solution solve_from_perturbed_start(const Scene& s, AddResiduals add_residuals) {
  PoseManifold manifold;
  double pose[7];
  const Vector6d delta = (Vector6d() << 0.01, -0.008, 0.012, 0.006, -0.008, 0.004).finished();
  pose_to_parameters(boxplus(s.T_world_body, delta), pose);
  Solution out;
  out.response = {s.black + 10.0, s.contrast * 0.8};
  ceres::Problem::Options options;
  options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(options);
  problem.AddParameterBlock(pose, 7, &manifold);
  add_residuals(problem, pose, out.response.data());
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = 50;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  out.error = boxminus(pose_from_parameters(pose), s.T_world_body);
  out.report = summary.BriefReport();
  return out;
}

TEST(TagPhotometricFactor, SolvePullsPerturbedPoseBackToTruth) {
  const Scene s = make_scene();
  const Solution solution =
      solve_from_perturbed_start(s, [&](ceres::Problem& problem, double* pose, double* response) {
        for (const auto& p : s.pixels)
          problem.AddResidualBlock(
              new TagPhotometricCost(p, s.pattern, kTagSize, s.T_world_tag, s.T_cam_body, 2.0),
              nullptr, pose, response);
      });
  const Vector6d& error = solution.error;
  const double* response = solution.response.data();
  // Noise-free data from the model itself: the truth is the exact minimum.
  EXPECT_LT(error.head<3>().norm(), 1e-6) << solution.report;
  EXPECT_LT(error.tail<3>().norm(), 1e-6);
  EXPECT_NEAR(response[0], s.black, 1e-4);
  EXPECT_NEAR(response[1], s.contrast, 1e-4);
}

// The patch form: a tag's pixels in one block with the Huber loss per pixel
// inside. Its squared residuals sum to the per-pixel costs under
// ceres::HuberLoss and its gradient J^T r is theirs, exactly.
TEST(TagPhotometricPatchFactor, IsThePerPixelCostsUnderAHuberLoss) {
  Scene s = make_scene();
  // Every tenth pixel an outlier (a specular spot, a smudge), beyond the threshold.
  for (std::size_t i = 0; i < s.pixels.size(); i += 10) s.pixels[i].intensity_dn = 250.0;
  const double sigma = 2.0, huber = 4.0;  // threshold in sigma units (8 DN)
  double pose[7];
  pose_to_parameters(boxplus(s.T_world_body,
                             (Vector6d() << 0.004, -0.002, 0.003, 0.002, 0.001, -0.003).finished()),
                     pose);
  double response[2] = {s.black + 3.0, s.contrast - 10.0};
  double* blocks[2] = {pose, response};
  const TagPhotometricPatchCost patch(s.pixels, s.pattern, kTagSize, s.T_world_tag, s.T_cam_body,
                                      sigma, huber);
  ASSERT_EQ(patch.num_residuals(), static_cast<int>(s.pixels.size()));
  const int n = patch.num_residuals();
  Eigen::VectorXd r(n);
  Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor> J_pose(n, 7);
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> J_response(n, 2);
  double* jacobians[2] = {J_pose.data(), J_response.data()};
  ASSERT_TRUE(patch.Evaluate(blocks, r.data(), jacobians));

  const ceres::HuberLoss loss(huber);
  double cost = 0.0;
  Eigen::Matrix<double, 1, 7> gradient_pose = Eigen::Matrix<double, 1, 7>::Zero();
  Eigen::RowVector2d gradient_response = Eigen::RowVector2d::Zero();
  int beyond = 0;
  for (const auto& p : s.pixels) {
    const TagPhotometricCost single(p, s.pattern, kTagSize, s.T_world_tag, s.T_cam_body, sigma);
    double ri = 0.0, jp[7], jr[2];
    double* j[2] = {jp, jr};
    ASSERT_TRUE(single.Evaluate(blocks, &ri, j));
    double rho[3];
    loss.Evaluate(ri * ri, rho);
    cost += 0.5 * rho[0];
    // d/dx 0.5 rho(r^2) = rho'(r^2) r dr/dx
    gradient_pose += rho[1] * ri * Eigen::Map<const Eigen::Matrix<double, 1, 7>>(jp);
    gradient_response += rho[1] * ri * Eigen::Map<const Eigen::RowVector2d>(jr);
    beyond += std::abs(ri) > huber;
  }
  EXPECT_GT(beyond, static_cast<int>(s.pixels.size()) / 20);  // the loss was exercised
  EXPECT_NEAR(0.5 * r.squaredNorm(), cost, 1e-9 * cost);
  const Eigen::Matrix<double, 1, 7> patch_gradient_pose = r.transpose() * J_pose;
  const Eigen::RowVector2d patch_gradient_response = r.transpose() * J_response;
  EXPECT_LT((patch_gradient_pose - gradient_pose).norm(), 1e-9 * gradient_pose.norm());
  EXPECT_LT((patch_gradient_response - gradient_response).norm(), 1e-9 * gradient_response.norm());
}

TEST(TagPhotometricPatchFactor, JacobiansMatchCentralDifferencesThroughManifolds) {
  Scene s = make_scene();
  for (std::size_t i = 0; i < s.pixels.size(); i += 10) s.pixels[i].intensity_dn = 250.0;
  std::vector<TagPixelSample> subset;  // a few hundred pixels, outliers among them
  for (std::size_t i = 0; i < s.pixels.size(); i += 5) subset.push_back(s.pixels[i]);
  PoseManifold manifold;
  double pose[7];
  pose_to_parameters(s.T_world_body, pose);
  double response[2] = {s.black + 3.0, s.contrast - 10.0};
  const TagPhotometricPatchCost patch(subset, s.pattern, kTagSize, s.T_world_tag, s.T_cam_body, 2.0,
                                      4.0);
  const auto c = test::compare_jacobians(patch, {pose, response}, {&manifold, nullptr}, 1e-7);
  // As for one pixel: exact to rounding but where a footprint edge crosses a
  // cell edge within the step; the Huber branch is smooth away from |r| = k.
  EXPECT_LT(c.max_abs_error, 1e-5 * std::max(1.0, c.max_entry));
  EXPECT_GT(c.max_entry, 100.0);
}

TEST(TagPhotometricPatchFactor, SolvePullsPerturbedPoseBackThroughOutliers) {
  Scene s = make_scene();
  // Outliers saturated white on black cells: the Huber loss bounds their pull.
  for (std::size_t i = 0; i < s.pixels.size(); i += 10) s.pixels[i].intensity_dn = 250.0;
  const auto solve = [&](double huber) {
    return solve_from_perturbed_start(
               s,
               [&](ceres::Problem& problem, double* pose, double* response) {
                 problem.AddResidualBlock(
                     new TagPhotometricPatchCost(s.pixels, s.pattern, kTagSize, s.T_world_tag,
                                                 s.T_cam_body, 2.0, huber),
                     nullptr, pose, response);
               })
        .error;
  };
  const Vector6d robust = solve(4.0), plain = solve(0.0);
  // A tenth of the pixels off by up to 230 DN: least squares lands about a
  // millimetre off (measured 1.1 mm); with the loss an outlier weighs as 8 DN
  // at most and the pose stays within a tenth of that (0.14 mm).
  EXPECT_LT(robust.head<3>().norm(), 5e-4);
  EXPECT_LT(robust.tail<3>().norm(), 5e-4);
  EXPECT_LT(robust.head<3>().norm(), 0.5 * plain.head<3>().norm());
}

}  // namespace
}  // namespace fmc
