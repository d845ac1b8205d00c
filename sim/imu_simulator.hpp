// IMU readings of a simulated flight: angular rate and specific force from the
// flight path's analytic derivatives, plus Kalibr-style noise: white noise of
// continuous-time density sigma (discrete sigma * sqrt(rate)) and biases that
// random-walk from configured initial values (discrete sigma_b * sqrt(dt)).
#pragma once

#include <vector>

#include "core/calibration.hpp"
#include "core/imu_sample.hpp"
#include "sim/flight_path.hpp"

namespace fmc {

struct ImuSimulationConfig {
  double rate_hz = 200.0;
  ImuCalibration noise;  // densities and random walks (Kalibr units)
  Eigen::Vector3d initial_gyro_bias = Eigen::Vector3d::Zero();   // rad/s
  Eigen::Vector3d initial_accel_bias = Eigen::Vector3d::Zero();  // m/s^2
  bool add_noise = true;
  unsigned long long seed = 1;
  // The IMU's axes in the flight's body frame (the IMU sits at the body
  // origin): readings are rotated into the IMU frame.
  Eigen::Matrix3d R_body_imu = Eigen::Matrix3d::Identity();
};

struct ImuBiasState {
  TimeNs t = 0;
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();
};

struct SimulatedImu {
  std::vector<ImuSample> samples;
  std::vector<ImuBiasState> biases;  // the true biases at each sample
};

// Samples at t = k / rate_hz over the whole flight.
SimulatedImu simulate_imu(const FlightPath& path, const ImuSimulationConfig& config);

// The D455's IMU as in the paper's Table 3 (200 Hz).
ImuCalibration paper_imu_noise();

}  // namespace fmc
