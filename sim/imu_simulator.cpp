#include "sim/imu_simulator.hpp"

#include <cmath>
#include <random>

#include "core/error.hpp"

namespace fmc {

ImuCalibration paper_imu_noise() {
  ImuCalibration imu;
  imu.gyroscope_noise_density = 1.82007349e-3;
  imu.gyroscope_random_walk = 1.43678513e-5;
  imu.accelerometer_noise_density = 1.37516511e-2;
  imu.accelerometer_random_walk = 4.10302365e-4;
  imu.update_rate_hz = 200.0;
  return imu;
}

SimulatedImu simulate_imu(const FlightPath& path, const ImuSimulationConfig& config) {
  if (!(config.rate_hz > 0.0)) throw Error("imu: rate must be positive");
  std::mt19937_64 rng(config.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto gaussian3 = [&]() { return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)); };
  const double dt = 1.0 / config.rate_hz;
  const double sqrt_rate = std::sqrt(config.rate_hz), sqrt_dt = std::sqrt(dt);
  const ImuCalibration& n = config.noise;

  SimulatedImu out;
  Eigen::Vector3d gyro_bias = config.initial_gyro_bias, accel_bias = config.initial_accel_bias;
  const long count = static_cast<long>(std::floor(path.duration_s() * config.rate_hz)) + 1;
  out.samples.reserve(static_cast<std::size_t>(count));
  out.biases.reserve(static_cast<std::size_t>(count));
  for (long k = 0; k < count; ++k) {
    const TimeNs t =
        static_cast<TimeNs>(std::llround(static_cast<double>(k) * 1e9 / config.rate_hz));
    const KinematicState s = path.state(ns_to_seconds(t));
    const Eigen::Matrix3d R_imu_body = config.R_body_imu.transpose();
    ImuSample sample{t, R_imu_body * s.omega_body, R_imu_body * s.specific_force_body};
    if (config.add_noise) {
      sample.gyro += gyro_bias + n.gyroscope_noise_density * sqrt_rate * gaussian3();
      sample.accel += accel_bias + n.accelerometer_noise_density * sqrt_rate * gaussian3();
    }
    out.samples.push_back(sample);
    out.biases.push_back({t, gyro_bias, accel_bias});
    if (config.add_noise) {
      gyro_bias += n.gyroscope_random_walk * sqrt_dt * gaussian3();
      accel_bias += n.accelerometer_random_walk * sqrt_dt * gaussian3();
    }
  }
  return out;
}

}  // namespace fmc
