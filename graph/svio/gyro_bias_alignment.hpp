// The visual-inertial alignment of the gyroscope bias (paper Eq. 10, after
// VINS-Mono): relative rotations of consecutive frames from vision (SfM/PnP)
// against the IMU's preintegrated rotations, linearised in the bias:
//   min_dbg sum_k | 2 vec( (q_k,k+1^vis)^-1  Delta q_k  exp(J_k dbg) ) |^2,
// J_k = d Delta theta / d b_g of preintegration k. One Gauss-Newton step is
// exact to first order; a few iterations (with repropagation) converge.
#pragma once

#include <Eigen/Geometry>
#include <vector>

#include "factors/imu_preintegration.hpp"

namespace fmc {

struct GyroBiasAlignment {
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();  // the refined estimate
  double rms_rotation_error_rad = 0.0;                  // after the refinement
  bool observable = false;  // enough rotation excitation to solve for all axes
};

// `q_vision[k]` is the rotation from frame k+1 to frame k of the IMU
// (q_IR_k^-1 q_IR_k+1) from vision, for preintegration k between them.
// Preintegrations are repropagated at the estimate between iterations.
GyroBiasAlignment align_gyro_bias(std::vector<ImuPreintegrator>* preintegrations,
                                  const std::vector<Eigen::Quaterniond>& q_vision,
                                  int iterations = 3);

}  // namespace fmc
