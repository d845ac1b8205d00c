#include "factors/tag_photometric_factor.hpp"

#include <Eigen/Geometry>

namespace fmc {

namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

}  // namespace

TagPhotometricCost::TagPhotometricCost(const TagPixelSample& sample,
                                       std::shared_ptr<const TagPattern> pattern, double tag_size_m,
                                       const Pose& T_world_tag, const Pose& T_cam_body,
                                       double sigma_dn)
    : sample_(sample),
      pattern_(std::move(pattern)),
      tag_size_m_(tag_size_m),
      T_tag_world_(T_world_tag.inverse()),
      T_body_cam_(T_cam_body.inverse()),
      sigma_dn_(sigma_dn) {}

bool TagPhotometricCost::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_world_body(parameters[0]);
  const Eigen::Quaterniond q_world_body(Eigen::Map<const Eigen::Vector4d>(parameters[0] + 3));
  const double* response = parameters[1];
  // The camera centre (offset a_world from the body origin) and the pixel's
  // ray, in the world and in the tag frame.
  const Eigen::Vector3d a_world = q_world_body * T_body_cam_.p;
  const Eigen::Vector3d d_world = q_world_body * (T_body_cam_.q * sample_.ray_cam);
  const Eigen::Matrix3d R_tag_world = T_tag_world_.q.toRotationMatrix();
  const Eigen::Vector3d o = R_tag_world * (p_world_body + a_world) + T_tag_world_.p;
  const Eigen::Vector3d d = R_tag_world * d_world;
  if (!(d.z() * o.z() < 0.0)) return false;  // the ray does not meet the tag plane
  const double s = -o.z() / d.z();
  const Eigen::Vector3d X = o + s * d;
  if (!X.allFinite()) return false;
  Eigen::Vector2d gradient;
  const double w = pattern_->box_filtered(X.x(), X.y(), sample_.half_footprint_x_m,
                                          sample_.half_footprint_y_m, tag_size_m_, &gradient);
  residuals[0] = (sample_.intensity_dn - response[0] - response[1] * w) / sigma_dn_;
  if (jacobians == nullptr) return true;
  if (jacobians[1] != nullptr) {
    jacobians[1][0] = -1.0 / sigma_dn_;
    jacobians[1][1] = -w / sigma_dn_;
  }
  if (jacobians[0] != nullptr) {
    // The hit point moves with the ray's origin and direction, projected
    // along the ray onto the plane: dX = P (do + s dd), P = I - d e_z^T / d_z.
    // do = R_tw (dp + dtheta x a_w), dd = R_tw (dtheta x d_w), so
    //   dX/dp = P R_tw,  dX/dtheta = -P R_tw [a_w + s d_w]x  (theta: world, left).
    Eigen::Matrix3d P = Eigen::Matrix3d::Identity();
    P.col(2) -= d / d.z();
    const Eigen::RowVector3d dr_dX =
        (-response[1] / sigma_dn_) * Eigen::RowVector3d(gradient.x(), gradient.y(), 0.0);
    const Eigen::RowVector3d dr_dp = dr_dX * P * R_tag_world;
    const Eigen::RowVector3d dr_dtheta = -dr_dp * skew(a_world + s * d_world);
    // Ceres' quaternion tangent delta rotates by exp(delta) q with angle 2|delta|
    // (theta = 2 delta); its PlusJacobian Q (4 x 3, orthonormal columns) gives the
    // ambient row as (2 dr/dtheta) Q^T, since Q^T Q = I.
    const Eigen::Vector3d v = q_world_body.vec();
    const double qw = q_world_body.w();
    Eigen::Matrix<double, 4, 3> Q;
    Q.topRows<3>() = qw * Eigen::Matrix3d::Identity() - skew(v);
    Q.row(3) = -v.transpose();
    Eigen::Map<Eigen::Matrix<double, 1, 7>> J(jacobians[0]);
    J.head<3>() = dr_dp;
    J.tail<4>() = 2.0 * dr_dtheta * Q.transpose();
  }
  return true;
}

}  // namespace fmc
