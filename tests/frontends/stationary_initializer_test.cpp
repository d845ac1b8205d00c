// Stationary initialisation on the simulator's IMU: the gyroscope bias and
// the gravity direction from the still start, nothing while the drone moves.
#include "frontends/stationary_initializer.hpp"

#include <gtest/gtest.h>

#include "core/so3.hpp"
#include "sim/flight_simulation.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

TEST(StationaryInitializer, GyroBiasAndGravityFromTheStillStart) {
  SimulationConfig config = read_simulation_config(
      ConfigNode::load_file(std::string(FMC_SOURCE_DIR) + "/configs/sim/zigzag_cloudy.yaml"));
  const SimulatedFlight flight(config, 0.0);
  StationaryInitializer init(StationaryInitSettings{}, config.imu_calibration);
  std::optional<StationaryInit> result;
  std::size_t k = 0;
  for (; k < flight.imu().size() && !result; ++k) result = init.add(flight.imu()[k]);
  ASSERT_TRUE(result.has_value());
  const double t = ns_to_seconds(result->t - config.epoch_ns);
  EXPECT_NEAR(t, 1.0, 0.01);  // one window after the start, still on the ground
  const GroundTruthState& truth = flight.ground_truth()[k - 1];
  // Mean of 200 samples of 0.026 rad/s white noise: sigma 1.8 mrad/s per axis.
  EXPECT_LT((result->gyro_bias - truth.gyro_bias).norm(), 0.006);
  // Gravity direction: the IMU's true tilt (yaw removed), to the accelerometer
  // bias over g (~4 mrad) plus noise.
  const Eigen::Vector3d up_true = truth.T_world_body.q.conjugate() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up_estimated = result->q_IR_imu.conjugate() * Eigen::Vector3d::UnitZ();
  const double angle = std::acos(std::clamp(up_true.dot(up_estimated), -1.0, 1.0));
  EXPECT_LT(angle, 0.01);
  // IR's yaw: the IMU's optical (z) axis points along IR's +x.
  const Eigen::Vector3d forward = result->q_IR_imu * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(std::atan2(forward.y(), forward.x()), 0.0, 1e-9);
  // Taking off (3-5 s, accelerating upwards): no initialisation, flagged as
  // moving. (Cruising at constant velocity would pass: an IMU cannot tell.)
  StationaryInitializer in_flight(StationaryInitSettings{}, config.imu_calibration);
  std::optional<StationaryInit> late;
  for (std::size_t j = 620; j < 1000; ++j) late = late ? late : in_flight.add(flight.imu()[j]);
  EXPECT_FALSE(late.has_value());
  EXPECT_TRUE(in_flight.moving());
}

TEST(StationaryInitializer, NanIsAClearError) {
  ImuCalibration imu;
  imu.update_rate_hz = 200;
  StationaryInitializer init(StationaryInitSettings{}, imu);
  ImuSample s;
  s.t = 42;
  s.gyro.y() = std::nan("");
  EXPECT_EQ(test::error_of([&] { init.add(s); }), "IMU sample at 42 ns is not finite");
}

}  // namespace
}  // namespace fmc
