// SVIO's stationary initialisation (paper Sec. 3.2.2): while the drone sits on
// the take-off point, the mean angular rate is the gyroscope bias and the mean
// specific force points along gravity, which gives the gravity-aligned initial
// reference frame IR (z up, origin at the IMU, yaw of the IMU's z axis zero).
// Stillness is detected from the spread of the readings over a sliding window
// against the sensor's noise; while the vehicle moves, no result is given.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <deque>
#include <optional>

#include "core/calibration.hpp"
#include "core/imu_sample.hpp"

namespace fmc {

struct StationaryInitSettings {
  double window_s = 1.0;
  double spread_factor = 3.0;  // still: per-axis std under this x the white-noise std
  double gravity = 9.81;
  double gravity_tolerance = 0.5;  // |mean specific force| - g, m/s^2
};

struct StationaryInit {
  TimeNs t = 0;  // the last sample of the still window
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_IR_imu = Eigen::Quaterniond::Identity();  // IMU attitude in IR
  Eigen::Vector3d mean_specific_force = Eigen::Vector3d::Zero();
  int samples = 0;
};

class StationaryInitializer {
 public:
  StationaryInitializer(const StationaryInitSettings& settings, const ImuCalibration& imu);
  // Adds a sample; returns the initialisation once the last window_s were still.
  std::optional<StationaryInit> add(const ImuSample& sample);
  // Whether the window is full but the readings show motion.
  bool moving() const { return moving_; }

 private:
  StationaryInitSettings settings_;
  double gyro_std_ = 0.0, accel_std_ = 0.0;  // white-noise std per sample
  std::deque<ImuSample> window_;
  bool moving_ = false;
};

}  // namespace fmc
