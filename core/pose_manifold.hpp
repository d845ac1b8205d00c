// The parameter block of a pose in Ceres: 7 doubles [x y z qx qy qz qw], on the
// manifold R^3 x SO(3) (Eigen quaternion storage), 6 tangent dimensions.
#pragma once

#include <ceres/manifold.h>
#include <ceres/product_manifold.h>

#include "core/pose.hpp"

namespace fmc {

constexpr int kPoseParameterSize = 7;
constexpr int kPoseTangentSize = 6;

using PoseManifold =
    ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::EigenQuaternionManifold>;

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
