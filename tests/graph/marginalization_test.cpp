// Marginalisation: solving with the Schur-complement prior in place of the
// dropped state and its factors gives the full solution of the kept states
// (exact to first order when linearised at the optimum); its Jacobians are
// those of J (x [-] x0) through the manifolds.
#include "graph/solver/marginalization.hpp"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <random>

#include "core/pose_manifold.hpp"
#include "core/so3.hpp"
#include "factors/pose_factors.hpp"
#include "tests/support/factor_samples.hpp"
#include "tests/support/jacobian_checker.hpp"

namespace fmc {
namespace {

struct Chain {
  std::vector<std::vector<double>> poses;
  std::vector<std::unique_ptr<ceres::CostFunction>> relative;  // k -> k+1
  std::unique_ptr<ceres::CostFunction> first, last;            // absolute on 0 and on the last
};

Chain make_chain(int n, std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, 1.0);
  Chain c;
  std::vector<Pose> truth = {test::random_pose(rng)};
  for (int k = 1; k < n; ++k)
    truth.push_back(truth.back() * Pose(Eigen::Vector3d(1.0, 0.2 * noise(rng), 0.1 * noise(rng)),
                                        exp_so3(Eigen::Vector3d(0.0, 0.0, 0.2))));
  const auto noisy = [&](const Pose& T) {
    Vector6d d;
    for (int i = 0; i < 6; ++i) d[i] = 0.05 * noise(rng);
    return boxplus(T, d);
  };
  const Eigen::Matrix<double, 6, 6> W = Eigen::Matrix<double, 6, 6>::Identity() * 10.0;
  for (int k = 0; k + 1 < n; ++k) {
    const Pose m = noisy(truth[k].inverse() * truth[k + 1]);
    c.relative.push_back(std::make_unique<RelativePoseCost>(m.p, m.q, W));
  }
  const Pose a = noisy(truth.front()), b = noisy(truth.back());
  c.first = std::make_unique<AbsolutePoseCost>(a.p, a.q, W);
  c.last = std::make_unique<AbsolutePoseCost>(b.p, b.q, W);
  for (const auto& T : truth) c.poses.push_back(test::pose_block(noisy(T)));
  return c;
}

ceres::Problem::Options not_owning() {
  ceres::Problem::Options o;
  o.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  return o;
}

void solve(ceres::Problem* problem) {
  ceres::Solver::Options options;
  options.max_num_iterations = 100;
  options.function_tolerance = options.gradient_tolerance = options.parameter_tolerance = 1e-15;
  ceres::Solver::Summary summary;
  ceres::Solve(options, problem, &summary);
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.BriefReport();
}

TEST(Marginalization, PriorReproducesTheFullSolution) {
  std::mt19937_64 rng(5);
  PoseManifold manifold;
  for (int trial = 0; trial < 5; ++trial) {
    Chain c = make_chain(5, rng);
    // The full problem.
    ceres::Problem full(not_owning());
    for (auto& p : c.poses) full.AddParameterBlock(p.data(), 7, &manifold);
    full.AddResidualBlock(c.first.get(), nullptr, c.poses[0].data());
    full.AddResidualBlock(c.last.get(), nullptr, c.poses.back().data());
    for (std::size_t k = 0; k + 1 < c.poses.size(); ++k)
      full.AddResidualBlock(c.relative[k].get(), nullptr, c.poses[k].data(), c.poses[k + 1].data());
    solve(&full);
    const auto optimum = c.poses;
    // Drop pose 0 (its absolute factor and the 0-1 motion) into a prior on pose 1.
    const Marginalization m =
        marginalize({{c.first.get(), nullptr, {c.poses[0].data()}},
                     {c.relative[0].get(), nullptr, {c.poses[0].data(), c.poses[1].data()}}},
                    {{c.poses[0].data(), StateKind::kPose, true},
                     {c.poses[1].data(), StateKind::kPose, false}});
    ASSERT_EQ(m.kept.size(), 1u);
    const MarginalizationPriorCost prior(m.measurement, m.kinds, 1.0);
    EXPECT_EQ(prior.num_residuals(), 6);
    // Jacobians at the linearisation point, through the manifold.
    const auto cmp = test::compare_jacobians(prior, {c.poses[1].data()}, {&manifold});
    EXPECT_LT(cmp.max_abs_error, 1e-6 * std::max(1.0, cmp.max_entry));
    // The reduced problem from a perturbed start.
    for (std::size_t k = 1; k < c.poses.size(); ++k) {
      Vector6d d = Vector6d::Constant(0.1);
      c.poses[k] = test::pose_block(boxplus(pose_from_parameters(c.poses[k].data()), d));
    }
    ceres::Problem reduced(not_owning());
    for (std::size_t k = 1; k < c.poses.size(); ++k)
      reduced.AddParameterBlock(c.poses[k].data(), 7, &manifold);
    reduced.AddResidualBlock(const_cast<MarginalizationPriorCost*>(&prior), nullptr,
                             c.poses[1].data());
    reduced.AddResidualBlock(c.last.get(), nullptr, c.poses.back().data());
    for (std::size_t k = 1; k + 1 < c.poses.size(); ++k)
      reduced.AddResidualBlock(c.relative[k].get(), nullptr, c.poses[k].data(),
                               c.poses[k + 1].data());
    // Without the prior the answer differs: the prior carries information.
    {
      auto start = c.poses;
      ceres::Problem bare(not_owning());
      for (std::size_t k = 1; k < start.size(); ++k)
        bare.AddParameterBlock(start[k].data(), 7, &manifold);
      bare.AddResidualBlock(c.last.get(), nullptr, start.back().data());
      for (std::size_t k = 1; k + 1 < start.size(); ++k)
        bare.AddResidualBlock(c.relative[k].get(), nullptr, start[k].data(), start[k + 1].data());
      solve(&bare);
      EXPECT_GT(
          boxminus(pose_from_parameters(start[1].data()), pose_from_parameters(optimum[1].data()))
              .norm(),
          1e-3);
    }
    solve(&reduced);
    for (std::size_t k = 1; k < c.poses.size(); ++k) {
      const Vector6d d = boxminus(pose_from_parameters(c.poses[k].data()),
                                  pose_from_parameters(optimum[k].data()));
      EXPECT_LT(d.norm(), 1e-6) << "trial " << trial << " pose " << k;
    }
  }
}

}  // namespace
}  // namespace fmc
