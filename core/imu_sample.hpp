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

}  // namespace fmc
