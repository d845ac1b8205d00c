// IMU preintegration against a closed-form motion and the simulator's
// analytic flight, its bias Jacobians against re-integration, its covariance
// against Monte Carlo.
#include "factors/imu_preintegration.hpp"

#include <gtest/gtest.h>

#include <random>

#include "core/pose_manifold.hpp"
#include "core/so3.hpp"
#include "sim/imu_simulator.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

ImuNoiseParameters d455_noise() { return imu_noise_from_kalibr(paper_imu_noise()); }

// The 15 raw residuals (identity whitening) between true states.
Eigen::Matrix<double, 15, 1> raw_residual(const ImuPreintegrator& pre, const Pose& T_i,
                                          const Eigen::Vector3d& v_i, const Pose& T_j,
                                          const Eigen::Vector3d& v_j, const Eigen::Vector3d& ba,
                                          const Eigen::Vector3d& bg) {
  const ImuPreintegrationResidual residual(ImuPreintegrationMeasurement::of(pre),
                                           Matrix15d::Identity());
  double pi[7], pj[7];
  pose_to_parameters(T_i, pi);
  pose_to_parameters(T_j, pj);
  const double si[9] = {v_i.x(), v_i.y(), v_i.z(), ba.x(), ba.y(), ba.z(), bg.x(), bg.y(), bg.z()};
  const double sj[9] = {v_j.x(), v_j.y(), v_j.z(), ba.x(), ba.y(), ba.z(), bg.x(), bg.y(), bg.z()};
  Eigen::Matrix<double, 15, 1> r;
  residual(pi, si, pj, sj, r.data());
  return r;
}

// A motion midpoint integration represents exactly: a constant rate omega and
// a constant specific force along the rotation axis (so R(t) f = f in the
// start frame): Delta q = exp(omega T), Delta v = f T, Delta p = f T^2 / 2.
// 200 steps meet it to rounding (each ~1e-16 relative).
TEST(ImuPreintegration, MatchesAClosedFormMotionToMachinePrecision) {
  const Eigen::Vector3d omega(0.3, -0.2, 0.5);
  const Eigen::Vector3d force = 2.0 * omega.normalized();
  ImuPreintegrator pre(d455_noise(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  for (int k = 0; k <= 200; ++k) pre.add({5'000'000LL * k, omega, force});
  const double T = 1.0;
  ASSERT_NEAR(pre.dt(), T, 1e-15);
  EXPECT_LT(log_so3(exp_so3(omega * T).conjugate() * pre.delta_q()).norm(), 1e-13);
  EXPECT_LT((pre.delta_v() - force * T).norm(), 1e-13);
  EXPECT_LT((pre.delta_p() - 0.5 * force * T * T).norm(), 1e-13);
}

// Noise-free readings of the Zigzag flight (IMU frame), preintegrated
// over 1 s windows, meet the true states: midpoint integration at 200 Hz.
TEST(ImuPreintegration, ReproducesTheSimulatedFlight) {
  FlightPattern pattern;
  const FlightPath path(flight_segments(pattern), Pose(), FlightDynamics{});
  ImuSimulationConfig config;
  config.add_noise = false;  // no noise, no biases
  config.R_body_imu = exp_so3(Eigen::Vector3d(0.3, -0.2, 1.0)).toRotationMatrix();
  const SimulatedImu imu = simulate_imu(path, config);
  const Pose T_body_imu(Eigen::Vector3d::Zero(), Eigen::Quaterniond(config.R_body_imu));
  double worst_p = 0.0, worst_q = 0.0, worst_v = 0.0;
  for (std::size_t start = 1000; start + 200 < imu.samples.size(); start += 2000) {
    ImuPreintegrator pre(d455_noise(), config.initial_accel_bias, config.initial_gyro_bias);
    for (std::size_t k = start; k <= start + 200; ++k) pre.add(imu.samples[k]);
    const KinematicState a = path.state(ns_to_seconds(imu.samples[start].t));
    const KinematicState b = path.state(ns_to_seconds(imu.samples[start + 200].t));
    const auto r =
        raw_residual(pre, a.T_world_body * T_body_imu, a.v_world, b.T_world_body * T_body_imu,
                     b.v_world, config.initial_accel_bias, config.initial_gyro_bias);
    worst_p = std::max(worst_p, r.segment<3>(0).norm());
    worst_q = std::max(worst_q, r.segment<3>(3).norm());
    worst_v = std::max(worst_v, r.segment<3>(6).norm());
  }
  std::printf("1 s windows: worst |r_p| %.2e m, |r_q| %.2e rad, |r_v| %.2e m/s\n", worst_p, worst_q,
              worst_v);
  // Midpoint error: O(dt^3 jerk) per step, ~4 um over 1 s measured; 10x margin.
  EXPECT_LT(worst_p, 5e-5);
  EXPECT_LT(worst_q, 1e-5);
  EXPECT_LT(worst_v, 5e-5);
}

std::vector<ImuSample> wobbly_samples(int count) {
  std::vector<ImuSample> out;
  for (int k = 0; k < count; ++k) {
    const double t = 0.005 * k;
    ImuSample s;
    s.t = static_cast<TimeNs>(k) * 5'000'000;
    s.gyro = Eigen::Vector3d(0.4 * std::sin(2 * t), -0.3 * std::cos(3 * t), 0.5 + 0.2 * t);
    s.accel = Eigen::Vector3d(0.8 * std::cos(4 * t), 0.5 * std::sin(3 * t), 9.81 + 0.3 * t);
    out.push_back(s);
  }
  return out;
}

// First-order bias correction: the Jacobians predict re-integration to
// second order in the bias change.
TEST(ImuPreintegration, BiasJacobiansPredictReintegration) {
  const auto samples = wobbly_samples(101);
  const Eigen::Vector3d ba(0.05, -0.02, 0.03), bg(0.004, 0.002, -0.003);
  ImuPreintegrator base(d455_noise(), ba, bg);
  for (const auto& s : samples) base.add(s);
  const Matrix15d& J = base.jacobian();
  for (const double scale : {1e-3, 1e-2}) {
    const Eigen::Vector3d dba = scale * Eigen::Vector3d(1.0, -0.5, 0.7);
    const Eigen::Vector3d dbg = 0.1 * scale * Eigen::Vector3d(-0.3, 0.8, 0.5);
    ImuPreintegrator moved = base;
    moved.repropagate(ba + dba, bg + dbg);
    const Eigen::Vector3d predicted_p =
        base.delta_p() + J.block<3, 3>(0, 9) * dba + J.block<3, 3>(0, 12) * dbg;
    const Eigen::Vector3d predicted_v =
        base.delta_v() + J.block<3, 3>(6, 9) * dba + J.block<3, 3>(6, 12) * dbg;
    const Eigen::Quaterniond predicted_q = base.delta_q() * exp_so3(J.block<3, 3>(3, 12) * dbg);
    const double change = (moved.delta_p() - base.delta_p()).norm();
    // Second order: the miss shrinks 100x for a 10x smaller bias change.
    const double miss_p = (moved.delta_p() - predicted_p).norm();
    EXPECT_LT(miss_p, 0.02 * change) << scale;
    EXPECT_LT((moved.delta_v() - predicted_v).norm(),
              0.02 * (moved.delta_v() - base.delta_v()).norm());
    EXPECT_LT(log_so3(predicted_q.conjugate() * moved.delta_q()).norm(), 1e-3 * scale);
  }
  // Repropagation is a fresh preintegration at the new biases.
  ImuPreintegrator fresh(d455_noise(), ba * 2.0, bg * 2.0);
  for (const auto& s : samples) fresh.add(s);
  ImuPreintegrator again = base;
  again.repropagate(ba * 2.0, bg * 2.0);
  EXPECT_LT((fresh.delta_p() - again.delta_p()).norm(), 1e-15);
  EXPECT_LT((fresh.covariance() - again.covariance()).norm(), 1e-18);
}

// The propagated covariance of [dp, dtheta, dv] matches the spread of
// preintegrations of noisy readings (noise density x sqrt(rate) per sample).
TEST(ImuPreintegration, CovarianceMatchesMonteCarlo) {
  const auto samples = wobbly_samples(101);  // 0.5 s
  const ImuNoiseParameters noise = d455_noise();
  const Eigen::Vector3d ba = Eigen::Vector3d::Zero(), bg = Eigen::Vector3d::Zero();
  ImuPreintegrator clean(noise, ba, bg);
  for (const auto& s : samples) clean.add(s);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  const double sa = noise.accel_noise_density * std::sqrt(200.0);
  const double sg = noise.gyro_noise_density * std::sqrt(200.0);
  constexpr int kRuns = 6000;
  Eigen::Matrix<double, 9, 9> sample_cov = Eigen::Matrix<double, 9, 9>::Zero();
  for (int run = 0; run < kRuns; ++run) {
    ImuPreintegrator noisy(noise, ba, bg);
    for (auto s : samples) {
      for (int i = 0; i < 3; ++i) {
        s.accel[i] += sa * n(rng);
        s.gyro[i] += sg * n(rng);
      }
      noisy.add(s);
    }
    Eigen::Matrix<double, 9, 1> e;
    e << noisy.delta_p() - clean.delta_p(), log_so3(clean.delta_q().conjugate() * noisy.delta_q()),
        noisy.delta_v() - clean.delta_v();
    sample_cov += e * e.transpose() / kRuns;
  }
  const Eigen::Matrix<double, 9, 9> predicted = clean.covariance().topLeftCorner<9, 9>();
  std::printf("Monte Carlo / propagated variance:");
  for (int i = 0; i < 9; ++i) std::printf(" %.3f", sample_cov(i, i) / predicted(i, i));
  std::printf("\n");
  for (int i = 0; i < 9; ++i) {
    // Issue 5: within 10 %. 6000 runs: a variance's sampling error is
    // sqrt(2 / 6000) = 1.8 % (3 sigma 5.5 %); the midpoint scheme's correlated
    // noise model is exact only to first order (2000 runs: 0.94-1.00).
    EXPECT_NEAR(sample_cov(i, i) / predicted(i, i), 1.0, 0.10)
        << "state " << i << ": " << sample_cov(i, i) << " vs " << predicted(i, i);
  }
}

// A gap in the IMU stream bridged (add_gap): the closed-form motion across
// a 0.5 s gap still integrates to it (the readings each side are the same),
// the covariance across the gap is the gap noise's (velocity variance
// sigma^2 T per axis: each midpoint step adds 0.25 dt^2 x 2 draws x 2 sigma^2
// / dt; the rotation noise times the 2 m/s^2 force adds ~0.04), and a preintegration of
// one frame inside the gap has an information matrix (its steps are 5 ms).
TEST(ImuPreintegration, AGapIsBridgedWithItsOwnNoise) {
  const Eigen::Vector3d omega(0.3, -0.2, 0.5);
  const Eigen::Vector3d force = 2.0 * omega.normalized();
  ImuNoiseParameters gap = d455_noise();
  gap.accel_noise_density = 1.0;
  gap.gyro_noise_density = 0.3;
  ImuPreintegrator bridged(d455_noise(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  bridged.add_gap(200'000'000LL, 700'000'000LL, gap);
  for (int k = 0; k <= 200; ++k) {
    const TimeNs t = 5'000'000LL * k;
    if (t > 200'000'000LL && t < 700'000'000LL) continue;  // nothing measured
    bridged.add({t, omega, force});
  }
  EXPECT_LT(log_so3(exp_so3(omega).conjugate() * bridged.delta_q()).norm(), 1e-12);
  EXPECT_LT((bridged.delta_v() - force).norm(), 1e-12);
  const double velocity_variance = bridged.covariance().block<3, 3>(6, 6).trace() / 3.0;
  EXPECT_NEAR(velocity_variance, 1.0 * 1.0 * 0.5, 0.1);
  EXPECT_THROW(bridged.add_gap(5, 5, gap), Error);

  ImuPreintegrator inside(d455_noise(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  inside.add_gap(0, 500'000'000LL, gap);
  inside.add({100'000'000LL, omega, force});
  inside.add({133'333'333LL, omega, force});  // a frame's sample, interpolated in the gap
  EXPECT_EQ(imu_preintegration_sqrt_information(inside).size(), 225u);
}

TEST(ImuPreintegration, BadSamplesAreClearErrors) {
  ImuPreintegrator pre(d455_noise(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ImuSample s;
  s.t = 100;
  pre.add(s);
  s.t = 100;
  EXPECT_EQ(test::error_of([&] { pre.add(s); }),
            "IMU sample at 100 ns is not after the previous one (100 ns)");
  s.t = 200;
  s.accel.x() = std::nan("");
  EXPECT_EQ(test::error_of([&] { pre.add(s); }), "IMU sample at 200 ns is not finite");
}

}  // namespace
}  // namespace fmc
