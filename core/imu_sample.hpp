// One inertial measurement in the IMU frame.
#pragma once

#include <Eigen/Core>

#include "core/time.hpp"

namespace fmc {

struct ImuSample {
  TimeNs t = 0;
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();   // angular rate, rad/s
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  // specific force, m/s^2
};

// The IMU sample at time t, linear between two bracketing samples a and b.
inline ImuSample interpolate(const ImuSample& a, const ImuSample& b, TimeNs t) {
  if (b.t <= a.t) return b;
  const double s = static_cast<double>(t - a.t) / static_cast<double>(b.t - a.t);
  ImuSample out;
  out.t = t;
  out.gyro = (1.0 - s) * a.gyro + s * b.gyro;
  out.accel = (1.0 - s) * a.accel + s * b.accel;
  return out;
}

}  // namespace fmc
