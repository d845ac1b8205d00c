// SVIO's dynamic start on the simulator: a Zigzag flight joined at 30 s, in
// cruise, where the stationary check sees motion and the visual-inertial
// alignment (graph/svio/visual_inertial_initializer.hpp) gives the start state.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/config.hpp"
#include "core/so3.hpp"
#include "factors/registries.hpp"
#include "graph/svio/svio_odometry.hpp"
#include "graph/svio/visual_inertial_initializer.hpp"
#include "sim/simulated_stream.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

const GroundTruthState& truth_at(const SimulatedFlight& flight, TimeNs t) {
  const auto& gt = flight.ground_truth();
  return *std::lower_bound(gt.begin(), gt.end(), t,
                           [](const GroundTruthState& s, TimeNs v) { return s.t < v; });
}

TEST(SvioStart, JoinsAFlightInCruiseWithADynamicStart) {
  const std::string source = FMC_SOURCE_DIR;
  SimulationConfig config =
      read_simulation_config(ConfigNode::load_file(source + "/configs/sim/zigzag_sunny.yaml"));
  const auto flight = std::make_shared<const SimulatedFlight>(config, 40.0);
  const double join_s = 30.0;
  SimulatedFlightStream stream(flight, "sim", join_s);
  const ConfigNode pipeline = ConfigNode::load_file(source + "/configs/pipelines/fmc_svil.yaml");
  const auto registries = make_registries();
  const SvioSettings settings = read_svio_settings(pipeline["svio"], *registries, 1);
  ASSERT_EQ(settings.start_mode, SvioSettings::StartMode::kAuto);
  SvioOdometry odometry(settings, config.cameras, config.imu_calibration, *registries);
  std::vector<SvioEstimate> estimates;
  while (auto event = stream.next())
    for (SvioEstimate& e : odometry.process(*event)) estimates.push_back(std::move(e));

  ASSERT_TRUE(odometry.dynamic_initialization().has_value()) << "no dynamic start";
  EXPECT_FALSE(odometry.initialization().has_value()) << "a stationary start in cruise";
  const DynamicInit& init = *odometry.dynamic_initialization();
  const double start_s = ns_to_seconds(init.t - config.epoch_ns);
  std::printf("%s\nat %.2f s\n", describe(init).c_str(), start_s);
  EXPECT_LT(start_s - join_s, 3.0);

  // Against the truth in the IMU frame (IR's yaw is its own).
  const GroundTruthState& truth = truth_at(*flight, init.t);
  ASSERT_LT(std::abs(ns_to_seconds(truth.t - init.t)), 0.006);
  const Eigen::Quaterniond& q_world_imu = truth.T_world_body.q;
  const Eigen::Vector3d up_true = q_world_imu.conjugate() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up = init.q_IR_imu.conjugate() * Eigen::Vector3d::UnitZ();
  const double gravity_error = std::acos(std::clamp(up.dot(up_true), -1.0, 1.0));
  const Eigen::Vector3d v_error =
      init.q_IR_imu.conjugate() * init.v_IR - q_world_imu.conjugate() * truth.v_world;
  const Eigen::Vector3d bg_error = init.gyro_bias - truth.gyro_bias;
  std::printf("gravity %.3f deg off, velocity %.3f m/s off, gyro bias %.4f rad/s off\n",
              gravity_error * 180.0 / M_PI, v_error.norm(), bg_error.norm());
  // The alignment leaves the accelerometer bias to the window: gravity's
  // direction is off by up to |b_a| / g beyond the solve's own spread, and
  // the velocities by |b_a| times the span.
  const double b_a = truth.accel_bias.norm();
  EXPECT_LT(gravity_error, 3.0 * init.gravity_direction_sigma_rad + b_a / 9.81);
  EXPECT_LT(v_error.norm(), 3.0 * std::sqrt(3.0) * init.velocity_sigma_mps + b_a * init.span_s);
  // Gyro white noise over the span (0.026 rad/s per sample at 200 Hz, mean
  // over 300 samples: 1.5e-3 rad/s) and PnP's rotations: within 3 of those.
  EXPECT_LT(bg_error.norm(), 0.005);

  // Then SVIO tracks: aligned at its first pose, within 1 % of the path
  // flown since (issue 30's drift bound) plus the start's velocity error over
  // the first second.
  ASSERT_GT(estimates.size(), 200u);
  const Pose T_world_IR = truth_at(*flight, estimates.front().t).T_world_body *
                          estimates.front().state.T_IR_imu.inverse();
  double path_m = 0.0, worst_excess = -1e9;
  Eigen::Vector3d previous = truth_at(*flight, estimates.front().t).T_world_body.p;
  for (const SvioEstimate& e : estimates) {
    const Eigen::Vector3d p_true = truth_at(*flight, e.t).T_world_body.p;
    path_m += (p_true - previous).norm();
    previous = p_true;
    const double error = ((T_world_IR * e.state.T_IR_imu).p - p_true).norm();
    worst_excess = std::max(worst_excess, error - (0.01 * path_m + v_error.norm() * 1.0));
    EXPECT_NE(e.health.health, SvioHealth::kDiverged) << "at " << e.t;
  }
  const double final_error = ((T_world_IR * estimates.back().state.T_IR_imu).p - previous).norm();
  std::printf("%zu frames, %.1f m flown, final error %.3f m\n", estimates.size(), path_m,
              final_error);
  EXPECT_LT(worst_excess, 0.0);
}

TEST(SvioStart, ModeAndDynamicSettingsAreChecked) {
  const auto registries = make_registries();
  const auto error = [&](const std::string& yaml) {
    return test::error_of(
        [&] { read_svio_settings(ConfigNode::parse(yaml, "p.yaml"), *registries, 1); });
  };
  EXPECT_NE(error("initialization: {mode: sideways}")
                .find("initialization.mode: must be stationary, dynamic or auto, not 'sideways'"),
            std::string::npos);
  EXPECT_NE(error("initialization: {dynamic: {span_s: 0.1}}").find("span_s"), std::string::npos);
  EXPECT_NE(error("initialization: {dynamic: {min_inliers: 3}}").find("min_inliers"),
            std::string::npos);
  const SvioSettings s = read_svio_settings(
      ConfigNode::parse("initialization: {mode: dynamic, dynamic: {span_s: 2}}", "p.yaml"),
      *registries, 1);
  EXPECT_EQ(s.start_mode, SvioSettings::StartMode::kDynamic);
  EXPECT_EQ(s.dynamic_initialization.span_s, 2.0);
}

}  // namespace
}  // namespace fmc
