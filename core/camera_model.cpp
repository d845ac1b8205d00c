#include "core/camera_model.hpp"

#include <cmath>

#include "core/distortion.hpp"

namespace fmc {

CameraModel::CameraModel(const CameraCalibration& c)
    : fx_(c.intrinsics[0]),
      fy_(c.intrinsics[1]),
      cx_(c.intrinsics[2]),
      cy_(c.intrinsics[3]),
      model_(c.distortion),
      k_(c.distortion_coeffs),
      width_(c.width),
      height_(c.height) {}

Eigen::Vector2d CameraModel::distort(const Eigen::Vector2d& u) const {
  return apply_distortion(model_, k_, u);
}

Eigen::Matrix2d CameraModel::distortion_jacobian(const Eigen::Vector2d& u) const {
  // Central differences are exact enough for Newton's direction (the
  // residual, not the Jacobian, sets the final accuracy).
  const double h = 1e-7;
  Eigen::Matrix2d J;
  J.col(0) = (distort(u + Eigen::Vector2d(h, 0)) - distort(u - Eigen::Vector2d(h, 0))) / (2 * h);
  J.col(1) = (distort(u + Eigen::Vector2d(0, h)) - distort(u - Eigen::Vector2d(0, h))) / (2 * h);
  return J;
}

Eigen::Vector2d CameraModel::undistort(const Eigen::Vector2d& d) const {
  if (model_ == DistortionModel::kNone) return d;
  Eigen::Vector2d u = d;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector2d r = distort(u) - d;
    if (r.norm() < 1e-14) break;
    u -= distortion_jacobian(u).inverse() * r;
  }
  return u;
}

Eigen::Vector2d CameraModel::to_pixel(const Eigen::Vector2d& d) const {
  return {fx_ * d.x() + cx_, fy_ * d.y() + cy_};
}

Eigen::Vector2d CameraModel::from_pixel(const Eigen::Vector2d& px) const {
  return {(px.x() - cx_) / fx_, (px.y() - cy_) / fy_};
}

std::optional<Eigen::Vector2d> CameraModel::project(const Eigen::Vector3d& p) const {
  if (p.z() <= 1e-9) return std::nullopt;
  return to_pixel(distort(p.head<2>() / p.z()));
}

Eigen::Vector3d CameraModel::ray(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d u = undistort(from_pixel(pixel));
  return Eigen::Vector3d(u.x(), u.y(), 1.0).normalized();
}

}  // namespace fmc
