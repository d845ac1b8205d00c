// Generic tests run on every registered factor type (built-ins and the
// example plugin): zero residual at the truth, Jacobians against central
// differences through the manifolds, and a small solve that pulls a
// perturbed state back to the truth.
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include "core/pose_manifold.hpp"
#include "factors/pose_factors.hpp"
#include "factors/registries.hpp"
#include "tests/support/factor_samples.hpp"
#include "tests/support/jacobian_checker.hpp"

namespace fmc {
namespace {

std::unique_ptr<Registries> registries_with_plugins() {
  auto registries = make_registries();
  registries->load_plugin(std::string(FMC_PLUGIN_DIR) + "/libfmc_altitude_factor.so");
  return registries;
}

class EveryFactor : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    registries_ = registries_with_plugins();
    makers_ = test::factor_sample_makers();
    ASSERT_TRUE(makers_.count(GetParam())) << "no sample maker for factor '" << GetParam() << "'";
    type_ = registries_->factors.at(GetParam()).value;
  }
  // The sample's states' kinds: the type's, or the sample's own for a type
  // of variable arity.
  std::vector<StateKind> kinds_of(const test::FactorSample& s) const {
    return type_->variable_arity() ? s.kinds : type_->state_kinds();
  }
  std::unique_ptr<Registries> registries_;
  std::map<std::string, test::SampleMaker> makers_;
  std::shared_ptr<const FactorType> type_;
};

TEST(FactorRegistry, EveryRegisteredFactorHasGenericTests) {
  const auto registries = registries_with_plugins();
  const auto makers = test::factor_sample_makers();
  for (const auto& name : registries->factors.names()) {
    EXPECT_TRUE(makers.count(name))
        << "factor '" << name << "' has no sample in tests/support/factor_samples.hpp";
  }
  EXPECT_TRUE(registries->factors.contains("altitude")) << "the example plugin did not register";
}

TEST_P(EveryFactor, ZeroResidualAtTruth) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    test::FactorSample s = makers_.at(GetParam())(rng);
    auto cost = type_->create_cost_on(s.record, kinds_of(s));
    std::vector<double*> blocks;
    for (auto& b : s.truth) blocks.push_back(b.data());
    Eigen::VectorXd r(cost->num_residuals());
    ASSERT_TRUE(cost->Evaluate(blocks.data(), r.data(), nullptr));
    EXPECT_LT(r.norm(), 1e-9) << "trial " << trial;
  }
}

TEST_P(EveryFactor, JacobiansMatchCentralDifferencesThroughManifolds) {
  std::mt19937_64 rng(12);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    test::FactorSample s = makers_.at(GetParam())(rng);
    auto cost = type_->create_cost_on(s.record, kinds_of(s));
    // Away from the truth, so rotation and translation errors are not zero.
    std::vector<double*> blocks;
    std::vector<const ceres::Manifold*> manifolds;
    const auto kinds = kinds_of(s);
    for (std::size_t k = 0; k < s.truth.size(); ++k) {
      auto& b = s.truth[k];
      if (!s.jacobian_point.empty()) {
        b = s.jacobian_point[k];
      } else if (kinds[k] == StateKind::kPose) {
        Vector6d delta;
        for (int i = 0; i < 6; ++i) delta[i] = 0.3 * s.perturbation_scale * n(rng);
        b = test::pose_block(boxplus(pose_from_parameters(b.data()), delta));
      } else {
        test::perturb_euclidean(&b, rng);
      }
      manifolds.push_back(kinds[k].manifold);
      blocks.push_back(b.data());
    }
    // Step 1e-6 (unless the sample sets another): truncation error O(h^2 |r'''|) ~ 1e-11 and
    // rounding O(eps |r| / h) ~ 1e-9 for residuals of order 10 with S up to 3.
    const auto cmp = test::compare_jacobians(*cost, blocks, manifolds, s.jacobian_step);
    EXPECT_LT(cmp.max_abs_error, 1e-6 * std::max(1.0, cmp.max_entry)) << "trial " << trial;
  }
}

TEST_P(EveryFactor, SolvePullsPerturbedStateBackToTruth) {
  std::mt19937_64 rng(13);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    test::FactorSample s = makers_.at(GetParam())(rng);
    std::vector<std::vector<double>> estimate = s.truth;
    ceres::Problem::Options options;
    options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(options);
    std::vector<double*> blocks;
    const auto kinds = kinds_of(s);
    for (std::size_t i = 0; i < estimate.size(); ++i) {
      const bool pose = kinds[i] == StateKind::kPose;
      if (!s.hold_constant[i]) {
        if (pose) {
          Vector6d delta;
          const double scale = s.perturbation_scale;
          for (int k = 0; k < 3; ++k) delta[k] = 0.5 * scale * n(rng);  // ~0.5 m
          for (int k = 3; k < 6; ++k) delta[k] = 0.3 * scale * n(rng);  // ~17 deg
          estimate[i] = test::pose_block(boxplus(pose_from_parameters(estimate[i].data()), delta));
        } else {
          test::perturb_euclidean(&estimate[i], rng);
        }
      }
      blocks.push_back(estimate[i].data());
      problem.AddParameterBlock(blocks.back(), kinds[i].parameter_size, mutable_manifold(kinds[i]));
      if (s.hold_constant[i]) problem.SetParameterBlockConstant(blocks.back());
    }
    const double before = s.error(estimate);
    problem.AddResidualBlock(type_->create_cost_on(s.record, kinds).release(), nullptr, blocks);
    ceres::Solver::Options solver;
    solver.max_num_iterations = 50;
    solver.function_tolerance = 1e-14;
    solver.gradient_tolerance = 1e-14;
    solver.parameter_tolerance = 1e-14;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    ASSERT_TRUE(summary.IsSolutionUsable()) << summary.BriefReport();
    EXPECT_GT(before, 1e-2 * s.perturbation_scale);
    EXPECT_LT(s.error(estimate), 1e-6) << "trial " << trial << ": " << summary.BriefReport();
  }
}

// Every registered factor (built-ins and the plugin), from the registry itself,
// so a new factor cannot be left out of these tests.
std::vector<std::string> registered_factor_names() {
  return registries_with_plugins()->factors.names();
}

INSTANTIATE_TEST_SUITE_P(Registered, EveryFactor, ::testing::ValuesIn(registered_factor_names()),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace fmc

namespace fmc {
namespace {

// The analytic costs agree with the autodiff reference residuals in the
// tangent space (ambient Jacobians may differ along the quaternion's norm,
// which the manifold never moves).
TEST(PoseFactors, AnalyticJacobiansMatchAutodiffReference) {
  std::mt19937_64 rng(21);
  const PoseManifold manifold;
  for (int trial = 0; trial < 20; ++trial) {
    const Pose a = test::random_pose(rng), b = test::random_pose(rng), m = test::random_pose(rng);
    Eigen::Matrix<double, 6, 6> S = Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(
        test::random_sqrt_information(rng, 6).data());
    const RelativePoseCost relative(m.p, m.q, S);
    const ceres::AutoDiffCostFunction<RelativePoseResidual, 6, 7, 7> relative_ad(
        new RelativePoseResidual(m.p, m.q, S));
    const AbsolutePoseCost absolute(m.p, m.q, S);
    const ceres::AutoDiffCostFunction<AbsolutePoseResidual, 6, 7> absolute_ad(
        new AbsolutePoseResidual(m.p, m.q, S));
    std::vector<double> x = test::pose_block(a), y = test::pose_block(b);
    const double* blocks[] = {x.data(), y.data()};
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> plus_x, plus_y;
    manifold.PlusJacobian(x.data(), plus_x.data());
    manifold.PlusJacobian(y.data(), plus_y.data());
    const auto compare = [&](const ceres::CostFunction& analytic,
                             const ceres::CostFunction& reference, int n_blocks) {
      Eigen::Matrix<double, 6, 7, Eigen::RowMajor> J[2], K[2];
      double* jac[] = {J[0].data(), J[1].data()};
      double* kac[] = {K[0].data(), K[1].data()};
      Eigen::Matrix<double, 6, 1> r, s;
      analytic.Evaluate(blocks, r.data(), jac);
      reference.Evaluate(blocks, s.data(), kac);
      EXPECT_LT((r - s).norm(), 1e-10);
      for (int i = 0; i < n_blocks; ++i) {
        const auto& P = i == 0 ? plus_x : plus_y;
        EXPECT_LT(((J[i] - K[i]) * P).cwiseAbs().maxCoeff(), 1e-10) << "block " << i;
      }
    };
    compare(relative, relative_ad, 2);
    compare(absolute, absolute_ad, 1);
  }
}

}  // namespace
}  // namespace fmc
