// Gyroscope-bias alignment (Eq. 10) on the simulated flight: true relative
// rotations stand in for vision, the IMU carries a known bias.
#include "graph/svio/gyro_bias_alignment.hpp"

#include <gtest/gtest.h>

#include "core/so3.hpp"
#include "sim/imu_simulator.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

TEST(GyroBiasAlignment, RecoversTheBiasFromVisionRotations) {
  FlightPattern pattern;
  const FlightPath path(flight_segments(pattern), Pose(), FlightDynamics{});
  ImuSimulationConfig config;
  config.add_noise = false;
  const SimulatedImu imu = simulate_imu(path, config);
  const Eigen::Vector3d bias(0.004, -0.003, 0.002);  // rad/s, added to the readings
  // Ten keyframe intervals of 0.3 s while the drone turns (20-23 s).
  std::vector<ImuPreintegrator> pre;
  std::vector<Eigen::Quaterniond> q_vision;
  const std::size_t first = 4000, step = 60;
  for (int k = 0; k < 10; ++k) {
    ImuPreintegrator p(imu_noise_from_kalibr(paper_imu_noise()), Eigen::Vector3d::Zero(),
                       Eigen::Vector3d::Zero());
    const std::size_t a = first + k * step, b = a + step;
    for (std::size_t j = a; j <= b; ++j) {
      ImuSample s = imu.samples[j];
      s.gyro += bias;
      p.add(s);
    }
    pre.push_back(p);
    const Eigen::Quaterniond qa = path.state(ns_to_seconds(imu.samples[a].t)).T_world_body.q;
    const Eigen::Quaterniond qb = path.state(ns_to_seconds(imu.samples[b].t)).T_world_body.q;
    q_vision.push_back(qa.conjugate() * qb);  // the IMU frame is the body frame here
  }
  const double before = log_so3(pre[0].delta_q().conjugate() * q_vision[0]).norm();
  const GyroBiasAlignment result = align_gyro_bias(&pre, q_vision);
  ASSERT_TRUE(result.observable);
  std::printf("bias error %.2e rad/s, rotation residual %.2e rad (from %.2e)\n",
              (result.gyro_bias - bias).norm(), result.rms_rotation_error_rad, before);
  // Noise-free: the only error is midpoint integration's (~1e-7 rad per 0.3 s).
  EXPECT_LT((result.gyro_bias - bias).norm(), 1e-5);
  EXPECT_LT(result.rms_rotation_error_rad, 1e-6);
  EXPECT_GT(before, 5e-4);
  // Mismatched inputs are a clear error.
  q_vision.pop_back();
  EXPECT_EQ(test::error_of([&] { align_gyro_bias(&pre, q_vision); }),
            "gyro bias alignment: need one vision rotation per preintegration");
}

}  // namespace
}  // namespace fmc
