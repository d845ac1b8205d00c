#include "frontends/triangulation.hpp"

#include <Eigen/SVD>

namespace fmc {

std::optional<Eigen::Vector3d> triangulate_stereo(const Eigen::Vector2d& l,
                                                  const Eigen::Vector2d& r,
                                                  const Pose& T_right_left,
                                                  const StereoTriangulationLimits& limits) {
  // Rows x P_row2 - P_row0 and y P_row2 - P_row1 of each camera's [R | t].
  Eigen::Matrix<double, 3, 4> P_left = Eigen::Matrix<double, 3, 4>::Zero();
  P_left.leftCols<3>().setIdentity();
  const Eigen::Matrix<double, 3, 4> P_right = T_right_left.matrix().topRows<3>();
  Eigen::Matrix4d A;
  A.row(0) = l.x() * P_left.row(2) - P_left.row(0);
  A.row(1) = l.y() * P_left.row(2) - P_left.row(1);
  A.row(2) = r.x() * P_right.row(2) - P_right.row(0);
  A.row(3) = r.y() * P_right.row(2) - P_right.row(1);
  const Eigen::Vector4d X = A.jacobiSvd(Eigen::ComputeFullV).matrixV().col(3);
  if (std::abs(X[3]) < 1e-12) return std::nullopt;  // at infinity
  const Eigen::Vector3d p_left = X.head<3>() / X[3];
  const Eigen::Vector3d p_right = T_right_left * p_left;
  if (p_left.z() < limits.min_depth_m || p_left.z() > limits.max_depth_m ||
      p_right.z() < limits.min_depth_m)
    return std::nullopt;
  const double e_left = (p_left.head<2>() / p_left.z() - l).norm();
  const double e_right = (p_right.head<2>() / p_right.z() - r).norm();
  if (e_left > limits.max_reprojection || e_right > limits.max_reprojection) return std::nullopt;
  return p_left;
}

}  // namespace fmc
