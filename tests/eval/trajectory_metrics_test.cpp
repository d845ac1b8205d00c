#include "eval/trajectory_metrics.hpp"

#include <gtest/gtest.h>

#include <random>

#include "core/error.hpp"
#include "core/so3.hpp"
#include "core/trajectory_io.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

Trajectory line(int n, TimeNs start, TimeNs step) {
  Trajectory t;
  for (int i = 0; i < n; ++i) {
    t.push_back({start + i * step, Pose(Eigen::Vector3d(0.5 * i, std::sin(0.3 * i), 0.1 * i * i),
                                        exp_so3(Eigen::Vector3d(0.0, 0.0, 0.05 * i)))});
  }
  return t;
}

TEST(Statistics, NumpySemantics) {
  const ErrorStatistics s = compute_statistics({1.0, 2.0, 3.0, 4.0});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);           // mean of the two middle values
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // population std (ddof = 0)
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(compute_statistics({3.0, 1.0, 2.0}).median, 2.0);
}

TEST(Association, NearestWithinMaxDiffFromTheShorterTrajectory) {
  const Trajectory ref = line(10, 0, 100'000'000);         // 0.0, 0.1, ... 0.9 s
  const Trajectory est = line(4, 5'000'000, 300'000'000);  // 0.005, 0.305, 0.605, 0.905
  const auto pairs = associate(ref, est, 0.01);
  ASSERT_EQ(pairs.size(), 4u);
  EXPECT_EQ(pairs[1], std::make_pair(std::size_t{3}, std::size_t{1}));
  EXPECT_EQ(associate(ref, est, 0.001).size(), 0u);
  // Ties go to the lower index, as numpy's argmin.
  const Trajectory mid = {{50'000'000, Pose()}};
  EXPECT_EQ(associate(ref, mid, 0.05)[0].first, 0u);
}

TEST(Alignment, UmeyamaRecoversAKnownSimilarity) {
  const Trajectory ref = line(30, 0, 100'000'000);
  const Eigen::Quaterniond q = exp_so3(Eigen::Vector3d(0.2, -0.4, 1.1));
  const Eigen::Vector3d t(3.0, -1.0, 2.0);
  const double scale = 0.8;
  Trajectory est = ref;
  // est = inverse similarity of ref, so aligning est gives ref back.
  for (auto& s : est)
    s.pose = Pose(q.conjugate() * (s.pose.p - t) / scale, q.conjugate() * s.pose.q);
  EvaluationOptions sim3;
  sim3.alignment = Alignment::kSim3;
  const EvaluationResult r = evaluate(ref, est, sim3);
  EXPECT_NEAR(r.alignment.scale, scale, 1e-12);
  EXPECT_LT(r.ape.max, 1e-9);
  EvaluationOptions se3;
  se3.alignment = Alignment::kSe3;
  EXPECT_GT(evaluate(ref, est, se3).ape.rmse, 0.1);  // the scale is not corrected
  EvaluationOptions none;
  EXPECT_GT(evaluate(ref, est, none).ape.rmse, 1.0);
}

TEST(Alignment, OriginMapsTheFirstPoseOntoTheReference) {
  const Trajectory ref = line(20, 0, 100'000'000);
  Trajectory est = ref;
  const Pose offset(Eigen::Vector3d(1, 2, 3), exp_so3(Eigen::Vector3d(0, 0, 0.5)));
  for (auto& s : est) s.pose = offset * s.pose;
  EvaluationOptions origin;
  origin.alignment = Alignment::kOrigin;
  EXPECT_LT(evaluate(ref, est, origin).ape.max, 1e-12);
}

TEST(Rpe, ZeroForARigidlyMovedCopyAndPositiveForNoise) {
  const Trajectory ref = line(20, 0, 100'000'000);
  Trajectory est = ref;
  const Pose offset(Eigen::Vector3d(1, 2, 3), exp_so3(Eigen::Vector3d(0.1, 0, 0.5)));
  for (auto& s : est) s.pose = offset * s.pose;
  EvaluationOptions none;
  EXPECT_LT(evaluate(ref, est, none).rpe.max, 1e-12);
  est[5].pose.p.x() += 0.1;
  const EvaluationResult r = evaluate(ref, est, none);
  EXPECT_EQ(r.rpe.count, 19u);
  EXPECT_NEAR(r.rpe.max, 0.1, 1e-9);
}

TEST(Evaluate, TooFewPairsIsAnError) {
  const Trajectory ref = line(5, 0, 100'000'000);
  const Trajectory est = line(5, 50'000'000'000, 100'000'000);
  EXPECT_THROW(evaluate(ref, est, EvaluationOptions{}), Error);
}

// What has no answer says so: a sim3 alignment of positions that do not
// spread (no scale), an association gap past what 64-bit nanoseconds hold,
// an RPE over fewer poses than its delta (no pairs: null, not 0).
TEST(Evaluate, UndefinedFiguresAreErrorsOrNull) {
  Trajectory still = line(5, 0, 100'000'000);
  for (StampedPose& s : still) s.pose.p.setZero();
  EvaluationOptions sim3;
  sim3.alignment = Alignment::kSim3;
  EXPECT_NE(test::error_of([&] { evaluate(still, still, sim3); }).find("do not spread"),
            std::string::npos);
  EvaluationOptions wide;
  wide.t_max_diff_s = 1e10;
  EXPECT_EQ(test::error_of([&] { evaluate(still, still, wide); }),
            "t_max_diff 10000000000.000000 s: must be in [0, 1e9] seconds");
  EvaluationOptions sparse;
  sparse.rpe_delta = 100;
  const EvaluationResult r = evaluate(line(5, 0, 100'000'000), line(5, 0, 100'000'000), sparse);
  EXPECT_EQ(r.rpe.count, 0u);
  const std::string json = to_json(r, sparse);
  EXPECT_NE(json.find("\"rpe\": null"), std::string::npos) << json;
  EXPECT_EQ(json.find("nan"), std::string::npos) << json;
  EXPECT_NE(format_statistics_row("RPE", r.rpe).find("no pairs"), std::string::npos);
}

}  // namespace
}  // namespace fmc
