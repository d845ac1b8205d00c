#include "frontends/stationary_initializer.hpp"

#include <cmath>

#include "core/error.hpp"

namespace fmc {

StationaryInitializer::StationaryInitializer(const StationaryInitSettings& settings,
                                             const ImuCalibration& imu)
    : settings_(settings) {
  if (!(imu.update_rate_hz > 0.0)) throw Error("stationary initialisation needs the IMU rate");
  gyro_std_ = imu.gyroscope_noise_density * std::sqrt(imu.update_rate_hz);
  accel_std_ = imu.accelerometer_noise_density * std::sqrt(imu.update_rate_hz);
}

std::optional<StationaryInit> StationaryInitializer::add(const ImuSample& sample) {
  if (!sample.gyro.allFinite() || !sample.accel.allFinite())
    throw InputError("IMU sample at " + std::to_string(sample.t) + " ns is not finite");
  window_.push_back(sample);
  const TimeNs span = static_cast<TimeNs>(settings_.window_s * 1e9);
  while (window_.size() > 1 && window_.back().t - window_.front().t > span) window_.pop_front();
  if (window_.back().t - window_.front().t < span * 0.99) return std::nullopt;
  const double n = static_cast<double>(window_.size());
  Eigen::Vector3d mean_w = Eigen::Vector3d::Zero(), mean_a = Eigen::Vector3d::Zero();
  for (const auto& s : window_) {
    mean_w += s.gyro / n;
    mean_a += s.accel / n;
  }
  Eigen::Vector3d var_w = Eigen::Vector3d::Zero(), var_a = Eigen::Vector3d::Zero();
  for (const auto& s : window_) {
    var_w += (s.gyro - mean_w).cwiseAbs2() / (n - 1.0);
    var_a += (s.accel - mean_a).cwiseAbs2() / (n - 1.0);
  }
  const double k = settings_.spread_factor;
  moving_ = var_w.cwiseSqrt().maxCoeff() > k * gyro_std_ ||
            var_a.cwiseSqrt().maxCoeff() > k * accel_std_ ||
            std::abs(mean_a.norm() - settings_.gravity) > settings_.gravity_tolerance;
  if (moving_) return std::nullopt;
  StationaryInit out;
  out.t = window_.back().t;
  out.gyro_bias = mean_w;
  out.mean_specific_force = mean_a;
  out.samples = static_cast<int>(window_.size());
  // At rest the accelerometer reads R^T g e_z: rotate its mean onto +z, then
  // take out the yaw (unobservable; IR's yaw is the IMU's at take-off).
  const Eigen::Quaterniond tilt =
      Eigen::Quaterniond::FromTwoVectors(mean_a, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d forward = tilt * Eigen::Vector3d::UnitZ();  // IMU z (the cameras' axis)
  const double yaw = std::atan2(forward.y(), forward.x());
  out.q_IR_imu = (Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()) * tilt).normalized();
  return out;
}

}  // namespace fmc
