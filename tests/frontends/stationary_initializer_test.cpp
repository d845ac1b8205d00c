// Stationary initialisation on the simulator's IMU: the gyroscope bias and
// the gravity direction from the still start, nothing while the drone moves.
#include "frontends/stationary_initializer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "core/so3.hpp"
#include "sim/flight_simulation.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

TEST(StationaryInitializer, GyroBiasAndGravityFromTheStillStart) {
  SimulationConfig config = read_simulation_config(
      ConfigNode::load_file(std::string(FMC_SOURCE_DIR) + "/configs/sim/zigzag_cloudy.yaml"));
  const SimulatedFlight flight(config, 0.0);
  StationaryInitializer init(StationaryInitSettings{});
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
  StationaryInitializer in_flight(StationaryInitSettings{});
  std::optional<StationaryInit> late;
  for (std::size_t j = 620; j < 1000; ++j) late = late ? late : in_flight.add(flight.imu()[j]);
  EXPECT_FALSE(late.has_value());
  EXPECT_TRUE(in_flight.moving());
}

// A drone at rest with its rotors turning: the accelerometer and gyro read
// gravity and the bias plus vibration of about the spread measured on EuRoC
// V1_01 (accelerometer 1 m/s^2, gyro 0.08 rad/s per axis, at 40-90 Hz).
std::vector<ImuSample> vibrating_rest(double seconds, const Eigen::Vector3d& gyro_bias,
                                      const Eigen::Vector3d& up_in_imu) {
  std::vector<ImuSample> imu;
  for (int k = 0; k <= static_cast<int>(seconds * 200); ++k) {
    const double t = k / 200.0;
    ImuSample s;
    s.t = static_cast<TimeNs>(std::llround(t * 1e9));
    const Eigen::Vector3d phase(std::sin(2 * M_PI * 83 * t), std::sin(2 * M_PI * 61 * t + 1),
                                std::sin(2 * M_PI * 47 * t + 2));
    s.gyro = gyro_bias + 0.11 * phase;
    s.accel = 9.81 * up_in_imu.normalized() + 1.4 * phase.reverse();
    imu.push_back(s);
  }
  return imu;
}

// Left-camera tracks of a view that moves by `px_per_s` along x.
std::map<long, Eigen::Vector2d> view(double t, double px_per_s, int tracks = 60) {
  std::map<long, Eigen::Vector2d> out;
  for (long id = 0; id < tracks; ++id)
    out.emplace(id, Eigen::Vector2d(20.0 + 10.0 * id + px_per_s * t, 100.0 + 3.0 * id));
  return out;
}

std::optional<StationaryInit> feed(StationaryInitializer& init, const std::vector<ImuSample>& imu,
                                   double px_per_s, int tracks) {
  TimeNs next_frame = 0;
  for (const ImuSample& s : imu) {
    if (s.t >= next_frame && tracks > 0) {
      init.add_frame(s.t, view(ns_to_seconds(s.t), px_per_s, tracks));
      next_frame += 50'000'000;  // 20 Hz
    }
    if (auto result = init.add(s)) return result;
  }
  return std::nullopt;
}

TEST(StationaryInitializer, StartsThroughRotorVibration) {
  const Eigen::Vector3d bias(-0.002, 0.021, 0.077), up(0.93, 0.01, -0.37);
  const std::vector<ImuSample> imu = vibrating_rest(3.0, bias, up);
  StationaryInitializer init{StationaryInitSettings{}};
  const std::optional<StationaryInit> result = feed(init, imu, 0.0, 60);
  ASSERT_TRUE(result.has_value()) << init.why_moving();
  EXPECT_NEAR(ns_to_seconds(result->t), 1.0, 0.01);
  EXPECT_EQ(result->tracks, 60);
  // Whole periods of the vibration do not all fit in 1 s: the mean keeps
  // under amplitude / (pi f T) of it, 0.11 / (pi 47) = 7e-4 rad/s.
  EXPECT_LT((result->gyro_bias - bias).cwiseAbs().maxCoeff(), 1e-3);
  const Eigen::Vector3d up_estimated = result->q_IR_imu.conjugate() * Eigen::Vector3d::UnitZ();
  EXPECT_LT(std::acos(std::clamp(up_estimated.dot(up.normalized()), -1.0, 1.0)), 0.01);
}

TEST(StationaryInitializer, AViewThatDriftsIsMotionTheImuCannotSee) {
  // Constant velocity looks like rest to an IMU; 3 px/s of drift in the
  // images does not (max_track_motion_px 2 within the 1 s window).
  const std::vector<ImuSample> imu = vibrating_rest(3.0, Eigen::Vector3d::Zero(), {0, 0, 1});
  StationaryInitializer drifting{StationaryInitSettings{}};
  EXPECT_FALSE(feed(drifting, imu, 3.0, 60).has_value());
  EXPECT_NE(drifting.why_moving().find("tracks moved"), std::string::npos) << drifting.why_moving();
  // 1 px/s stays within it; with too few tracks the IMU decides alone.
  StationaryInitializer slow{StationaryInitSettings{}};
  EXPECT_TRUE(feed(slow, imu, 1.0, 60).has_value());
  StationaryInitializer few_tracks{StationaryInitSettings{}};
  const auto blind = feed(few_tracks, imu, 3.0, 10);
  ASSERT_TRUE(blind.has_value());
  EXPECT_EQ(blind->tracks, 0);
}

TEST(StationaryInitializer, AShortPushIsSeenThroughTheWindowsMean) {
  // 0.2 s of 1.5 m/s^2 forward inside otherwise still readings: the window's
  // mean moves 0.3 m/s^2 only (|f| stays near g) but its segment does not.
  std::vector<ImuSample> imu = vibrating_rest(1.5, Eigen::Vector3d::Zero(), {0, 0, 1});
  for (ImuSample& s : imu)
    if (s.t > 400'000'000 && s.t < 600'000'000) s.accel.x() += 1.5;
  StationaryInitializer init{StationaryInitSettings{}};
  std::optional<StationaryInit> result;
  for (const ImuSample& s : imu)
    if (s.t <= 1'100'000'000) result = result ? result : init.add(s);
  EXPECT_FALSE(result.has_value());
  EXPECT_NE(init.why_moving().find("segment"), std::string::npos) << init.why_moving();
}

TEST(StationaryInitializer, SettingsAreChecked) {
  const auto error = [](const std::string& yaml) {
    return test::error_of(
        [&] { read_stationary_init_settings(ConfigNode::parse(yaml, "init.yaml")); });
  };
  EXPECT_NE(error("{spread_factor: 3}").find("spread_factor"), std::string::npos);
  EXPECT_NE(error("{max_track_motion_px: 0}").find("max_track_motion_px"), std::string::npos);
  EXPECT_NE(error("{window_s: 1, segment_s: 2}").find("segment_s"), std::string::npos);
  EXPECT_NE(error("{min_tracks: 0}").find("min_tracks"), std::string::npos);
  const StationaryInitSettings s =
      read_stationary_init_settings(ConfigNode::parse("{max_rate: 0.1}", "init.yaml"));
  EXPECT_EQ(s.max_rate, 0.1);
  EXPECT_EQ(s.window_s, 1.0);
}

TEST(StationaryInitializer, NanIsAClearError) {
  StationaryInitializer init(StationaryInitSettings{});
  ImuSample s;
  s.t = 42;
  s.gyro.y() = std::nan("");
  EXPECT_EQ(test::error_of([&] { init.add(s); }), "IMU sample at 42 ns is not finite");
}

}  // namespace
}  // namespace fmc
