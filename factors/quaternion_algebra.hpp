// Quaternion products as matrices on Eigen's coefficient order [x, y, z, w]
// (Hamilton): a * b = left(a) b = right(b) a. Used for analytic Jacobians,
// which are exact in the ambient coordinates because the products are
// bilinear in the coefficients.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/so3.hpp"

namespace fmc {

inline Eigen::Matrix4d quaternion_left(const Eigen::Quaterniond& a) {
  Eigen::Matrix4d m;
  m.topLeftCorner<3, 3>() = a.w() * Eigen::Matrix3d::Identity() + hat(a.vec());
  m.topRightCorner<3, 1>() = a.vec();
  m.bottomLeftCorner<1, 3>() = -a.vec().transpose();
  m(3, 3) = a.w();
  return m;
}

inline Eigen::Matrix4d quaternion_right(const Eigen::Quaterniond& b) {
  Eigen::Matrix4d m;
  m.topLeftCorner<3, 3>() = b.w() * Eigen::Matrix3d::Identity() - hat(b.vec());
  m.topRightCorner<3, 1>() = b.vec();
  m.bottomLeftCorner<1, 3>() = -b.vec().transpose();
  m(3, 3) = b.w();
  return m;
}

// d(conj(q)) / dq.
inline Eigen::Matrix4d conjugation_matrix() {
  return Eigen::Vector4d(-1.0, -1.0, -1.0, 1.0).asDiagonal();
}

// d/dq of vec(conj(q) * [v, 0] * q), which is R(q)^T v for a unit q (3x4).
inline Eigen::Matrix<double, 3, 4> rotate_inverse_jacobian(const Eigen::Quaterniond& q,
                                                           const Eigen::Vector3d& v) {
  const Eigen::Quaterniond v_bar(0.0, v.x(), v.y(), v.z());
  const Eigen::Quaterniond v_q = v_bar * q;
  const Eigen::Matrix4d d = quaternion_right(v_q) * conjugation_matrix() +
                            quaternion_left(q.conjugate()) * quaternion_left(v_bar);
  return d.topRows<3>();
}

}  // namespace fmc
