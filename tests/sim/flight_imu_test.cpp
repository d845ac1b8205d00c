#include <gtest/gtest.h>

#include "core/so3.hpp"
#include "sim/flight_path.hpp"
#include "sim/imu_simulator.hpp"

namespace fmc {
namespace {

FlightPath paper_flight(const std::string& pattern) {
  FlightPattern p;
  p.pattern = pattern;
  if (pattern == "s_shaped") p.height_amplitude_m = 2.0;
  return FlightPath(flight_segments(p),
                    Pose(Eigen::Vector3d(-3, 0, 0), exp_so3(Eigen::Vector3d(0, 0, 0.3))),
                    FlightDynamics{});
}

double path_length(const std::vector<PathSegment>& segments, bool pattern_only) {
  double length = 0.0;
  // Table 4 counts the pattern: after the climb, before the return.
  for (std::size_t i = pattern_only ? 1 : 0; i < segments.size() - (pattern_only ? 6 : 0); ++i) {
    length += segments[i].length();
  }
  return length;
}

TEST(FlightPattern, LengthsOfTable4) {
  FlightPattern zigzag;
  EXPECT_NEAR(path_length(flight_segments(zigzag), true), 136.0 + 4.0,
              1e-9);  // + the first half pass
  FlightPattern s_shape;
  s_shape.pattern = "s_shaped";
  s_shape.height_amplitude_m = 2.0;
  const double s_length = path_length(flight_segments(s_shape), true);
  std::printf("S-shaped pattern length %.1f m (Table 4: 109.8 m)\n", s_length);
  EXPECT_NEAR(s_length, 109.8, 1.0);  // 109.1 m: sweeps flattened at the sides
}

TEST(FlightPath, StartsAndEndsAtRestWithContinuousMotion) {
  for (const char* pattern : {"zigzag", "s_shaped"}) {
    const FlightPath path = paper_flight(pattern);
    const KinematicState start = path.state(0.0), end = path.state(path.duration_s());
    EXPECT_LT(start.v_world.norm() + start.omega_body.norm(), 1e-12);
    EXPECT_LT((start.specific_force_body - Eigen::Vector3d(0, 0, 9.81)).norm(), 1e-12);
    EXPECT_LT((end.T_world_body.p - start.T_world_body.p).norm(), 1e-9)
        << "returns to the take-off point";
    // Continuity: no jumps in velocity, specific force or angular rate over 1 ms.
    double max_speed = 0.0, worst_jump = 0.0;
    for (double t = 0.0; t < path.duration_s(); t += 0.01) {
      const KinematicState a = path.state(t), b = path.state(t + 1e-3);
      max_speed = std::max(max_speed, a.v_world.norm());
      worst_jump = std::max({worst_jump, (a.v_world - b.v_world).norm(),
                             (a.specific_force_body - b.specific_force_body).norm(),
                             (a.omega_body - b.omega_body).norm()});
    }
    std::printf("%s: %.0f s, peak speed %.2f m/s\n", pattern, path.duration_s(), max_speed);
    EXPECT_LT(worst_jump, 0.01) << pattern;
    EXPECT_GT(max_speed, 1.0);
  }
}

TEST(FlightPath, DerivativesAreConsistentWithThePoses) {
  // Velocity and angular rate against central differences of the poses.
  const FlightPath path = paper_flight("s_shaped");
  const double h = 1e-5;
  for (double t = 3.5; t < path.duration_s(); t += 7.3) {
    const KinematicState s = path.state(t), before = path.state(t - h), after = path.state(t + h);
    const Eigen::Vector3d v_numeric = (after.T_world_body.p - before.T_world_body.p) / (2 * h);
    EXPECT_LT((v_numeric - s.v_world).norm(), 1e-6) << "t = " << t;
    const Eigen::Vector3d a_numeric = (after.v_world - before.v_world) / (2 * h);
    EXPECT_LT((a_numeric - s.a_world).norm(), 1e-6) << "t = " << t;
    const Eigen::Vector3d omega_numeric =
        log_so3(before.T_world_body.q.conjugate() * after.T_world_body.q) / (2 * h);
    EXPECT_LT((omega_numeric - s.omega_body).norm(), 1e-6) << "t = " << t;
  }
}

// Midpoint strapdown integration of IMU samples from a known initial state.
struct Integrated {
  Pose pose;
  Eigen::Vector3d v;
};
Integrated integrate(const std::vector<ImuSample>& samples, std::size_t from, std::size_t to,
                     const Pose& start, const Eigen::Vector3d& v0) {
  Eigen::Quaterniond q = start.q;
  Eigen::Vector3d p = start.p, v = v0;
  const Eigen::Vector3d g(0, 0, -9.81);
  for (std::size_t k = from; k < to; ++k) {
    const double dt = ns_to_seconds(samples[k + 1].t - samples[k].t);
    const Eigen::Quaterniond q1 = q * exp_so3(0.5 * (samples[k].gyro + samples[k + 1].gyro) * dt);
    const Eigen::Vector3d a0 = q * samples[k].accel + g, a1 = q1 * samples[k + 1].accel + g;
    const Eigen::Vector3d a = 0.5 * (a0 + a1);
    p += v * dt + 0.5 * a * dt * dt;
    v += a * dt;
    q = q1.normalized();
  }
  return {Pose(p, q), v};
}

TEST(ImuSimulator, NoiseFreeIntegrationReproducesTheTrajectory) {
  const FlightPath path = paper_flight("s_shaped");
  ImuSimulationConfig config;
  config.noise = paper_imu_noise();
  config.add_noise = false;
  const SimulatedImu imu = simulate_imu(path, config);
  for (const double start_s : {5.0, 40.0, 100.0}) {
    const std::size_t from = static_cast<std::size_t>(start_s * 200.0), to = from + 2000;  // 10 s
    const KinematicState s0 = path.state(ns_to_seconds(imu.samples[from].t));
    const KinematicState s1 = path.state(ns_to_seconds(imu.samples[to].t));
    const Integrated end = integrate(imu.samples, from, to, s0.T_world_body, s0.v_world);
    const double error = (end.pose.p - s1.T_world_body.p).norm();
    std::printf("10 s from %.0f s: position error %.3f mm, rotation error %.2e rad\n", start_s,
                1e3 * error, end.pose.q.angularDistance(s1.T_world_body.q));
    EXPECT_LT(error, 1e-3);
  }
}

TEST(ImuSimulator, NoiseMatchesDensityTimesSqrtRate) {
  const FlightPath path = paper_flight("zigzag");
  ImuSimulationConfig clean, noisy;
  clean.noise = noisy.noise = paper_imu_noise();
  clean.add_noise = false;
  noisy.seed = 7;
  const SimulatedImu a = simulate_imu(path, clean), b = simulate_imu(path, noisy);
  // Noise = reading - truth - bias; its sample std over the flight.
  Eigen::Vector3d sum_g = Eigen::Vector3d::Zero(), sum_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d sq_g = Eigen::Vector3d::Zero(), sq_a = Eigen::Vector3d::Zero();
  const double n = static_cast<double>(a.samples.size());
  for (std::size_t k = 0; k < a.samples.size(); ++k) {
    const Eigen::Vector3d eg = b.samples[k].gyro - a.samples[k].gyro - b.biases[k].gyro_bias;
    const Eigen::Vector3d ea = b.samples[k].accel - a.samples[k].accel - b.biases[k].accel_bias;
    sum_g += eg;
    sum_a += ea;
    sq_g += eg.cwiseProduct(eg);
    sq_a += ea.cwiseProduct(ea);
  }
  const double expected_g = noisy.noise.gyroscope_noise_density * std::sqrt(200.0);
  const double expected_a = noisy.noise.accelerometer_noise_density * std::sqrt(200.0);
  for (int i = 0; i < 3; ++i) {
    const double std_g = std::sqrt(sq_g[i] / n - std::pow(sum_g[i] / n, 2));
    const double std_a = std::sqrt(sq_a[i] / n - std::pow(sum_a[i] / n, 2));
    // ~6e4 samples: the std's relative standard error is 1/sqrt(2n) ~ 0.3 %.
    EXPECT_NEAR(std_g / expected_g, 1.0, 0.05) << "axis " << i;
    EXPECT_NEAR(std_a / expected_a, 1.0, 0.05) << "axis " << i;
  }
  EXPECT_GT((b.biases.back().gyro_bias - b.biases.front().gyro_bias).norm(), 0.0)
      << "biases random-walk";
}

TEST(ImuSimulator, SameSeedSameReadingsDifferentSeedDifferentNoise) {
  const FlightPath path = paper_flight("zigzag");
  ImuSimulationConfig config;
  config.noise = paper_imu_noise();
  config.seed = 3;
  const SimulatedImu a = simulate_imu(path, config), b = simulate_imu(path, config);
  config.seed = 4;
  const SimulatedImu c = simulate_imu(path, config);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t k = 0; k < a.samples.size(); k += 997) {
    EXPECT_EQ(a.samples[k].gyro, b.samples[k].gyro);
    EXPECT_EQ(a.samples[k].accel, b.samples[k].accel);
  }
  EXPECT_NE(a.samples[100].accel, c.samples[100].accel);
}

}  // namespace
}  // namespace fmc
