// Pinhole cameras with Kalibr's distortion models: radtan (k1, k2, p1, p2)
// and equidistant (k1..k4). project() maps a point in the camera frame
// (z forward) to a distorted pixel; undistort() inverts the distortion by
// Newton iterations, giving the normalized ray of a pixel.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "core/calibration.hpp"

namespace fmc {

class CameraModel {
 public:
  explicit CameraModel(const CameraCalibration& calibration);

  int width() const { return width_; }
  int height() const { return height_; }
  double focal_x() const { return fx_; }

  // Normalized undistorted (x/z, y/z) -> distorted normalized coordinates.
  Eigen::Vector2d distort(const Eigen::Vector2d& undistorted) const;
  // Distorted normalized -> undistorted normalized (Newton, to 1e-12).
  Eigen::Vector2d undistort(const Eigen::Vector2d& distorted) const;

  // Pixel of a camera-frame point; nullopt behind the camera.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_cam) const;
  // Unit ray (camera frame) through a pixel; pixel centres sit at integer
  // coordinates (the OpenCV and Kalibr convention).
  Eigen::Vector3d ray(const Eigen::Vector2d& pixel) const;

  // Pixel <-> distorted normalized coordinates.
  Eigen::Vector2d to_pixel(const Eigen::Vector2d& distorted) const;
  Eigen::Vector2d from_pixel(const Eigen::Vector2d& pixel) const;

 private:
  Eigen::Matrix2d distortion_jacobian(const Eigen::Vector2d& undistorted) const;

  double fx_, fy_, cx_, cy_;
  DistortionModel model_;
  Eigen::Vector4d k_;
  int width_, height_;
};

}  // namespace fmc
