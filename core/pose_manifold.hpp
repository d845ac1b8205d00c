// The parameter block of a pose in Ceres: 7 doubles [x y z qx qy qz qw], on the
// manifold R^3 x SO(3) (Eigen quaternion storage), 6 tangent dimensions.
#pragma once

#include <ceres/manifold.h>

#include "core/pose.hpp"

namespace fmc {

constexpr int kPoseParameterSize = 7;
constexpr int kPoseTangentSize = 6;

// R^3 x SO(3) with Ceres' EigenQuaternionManifold for the rotation: the same
// maths as ceres::ProductManifold<EuclideanManifold<3>, EigenQuaternionManifold>,
// without its per-call scratch buffers (its PlusJacobian was ~6 % of a fusion
// solve). Tangent: [delta_p (3), delta_q (3)]; x [+] d = (p + d_p, exp(d_q) q).
class PoseManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;

 private:
  ceres::EigenQuaternionManifold rotation_;
};

// Ceres' EigenQuaternionManifold moves q to [cos|d|, sin|d| d/|d|] * q: a
// rotation by the angle 2|d|, so the manifold's rotation tangent is half the
// rotation vector. A covariance in the tangent (ceres::Covariance, or
// (J^T J)^-1 of Problem::Evaluate's tangent Jacobian) becomes one of
// [delta_p; theta], theta the rotation vector (left-multiplied, world), by this.
inline Matrix6d rotation_vector_covariance(const Matrix6d& tangent_covariance) {
  Matrix6d out = tangent_covariance;
  out.topRightCorner<3, 3>() *= 2.0;
  out.bottomLeftCorner<3, 3>() *= 2.0;
  out.bottomRightCorner<3, 3>() *= 4.0;
  return out;
}

inline void pose_to_parameters(const Pose& pose, double* parameters) {
  Eigen::Map<Eigen::Vector3d> position(parameters);
  Eigen::Map<Eigen::Vector4d> quaternion(parameters + 3);
  position = pose.p;
  quaternion = pose.q.normalized().coeffs();
}

inline Pose pose_from_parameters(const double* parameters) {
  return Pose(Eigen::Map<const Eigen::Vector3d>(parameters),
              Eigen::Quaterniond(Eigen::Map<const Eigen::Vector4d>(parameters + 3)));
}

}  // namespace fmc
