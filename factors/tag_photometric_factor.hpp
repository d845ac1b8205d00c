// tag_photometric: the brightness of one pixel on a tag against the world pose
// of the camera body, for the photometric refinement of Case 4 (beyond the
// paper). The pixel's ray (undistorted, so the distortion model is exact) is
// intersected with the tag's plane; the pattern, box-filtered over the pixel's
// footprint on the tag, predicts the brightness through an affine response
//   residual = (I - (a + b * W(x, y))) / sigma_dn,
// with W the white fraction of the footprint (TagPattern::box_filtered) and
// (a, b) the black level and contrast of this tag in this camera (unknowns:
// shading differs per tag and camera). Every pixel of every tag edge informs
// the pose, where the corners give four points per tag and are biased on small
// tags by the neighbouring cells' edges.
// Parameters: the body pose [p_world_body, q_world_body (x,y,z,w)] (7) and [a, b] (2).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>

#include "core/pose.hpp"
#include "core/tag_pattern.hpp"

namespace fmc {

struct TagPixelSample {
  double intensity_dn = 0.0;
  Eigen::Vector3d ray_cam;                                    // (x, y, 1), undistorted normalized
  double half_footprint_x_m = 0.0, half_footprint_y_m = 0.0;  // on the tag, at the start pose
};

struct TagPhotometricResidual {
  TagPhotometricResidual(const TagPixelSample& sample, std::shared_ptr<const TagPattern> pattern,
                         double tag_size_m, const Pose& T_world_tag, const Pose& T_cam_body,
                         double sigma_dn)
      : sample_(sample),
        pattern_(std::move(pattern)),
        tag_size_m_(tag_size_m),
        T_tag_world_(T_world_tag.inverse()),
        T_body_cam_(T_cam_body.inverse()),
        sigma_dn_(sigma_dn) {}

  template <typename T>
  bool operator()(const T* const pose, const T* const response, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_world_body(pose);
    const Eigen::Map<const Eigen::Quaternion<T>> q_world_body(pose + 3);
    // The camera centre and the pixel's ray in the tag frame.
    const Eigen::Quaternion<T> q_tag_cam =
        T_tag_world_.q.cast<T>() * q_world_body * T_body_cam_.q.cast<T>();
    const Eigen::Matrix<T, 3, 1> p_tag_cam =
        T_tag_world_.q.cast<T>() * (q_world_body * T_body_cam_.p.cast<T>() + p_world_body) +
        T_tag_world_.p.cast<T>();
    const Eigen::Matrix<T, 3, 1> d = q_tag_cam * sample_.ray_cam.cast<T>();
    if (!(d.z() * p_tag_cam.z() < T(0.0))) return false;  // the ray does not meet the tag plane
    const T s = -p_tag_cam.z() / d.z();
    const T x = p_tag_cam.x() + s * d.x(), y = p_tag_cam.y() + s * d.y();
    const T w = pattern_->box_filtered(x, y, sample_.half_footprint_x_m, sample_.half_footprint_y_m,
                                       tag_size_m_);
    residual[0] = (T(sample_.intensity_dn) - response[0] - response[1] * w) / T(sigma_dn_);
    return true;
  }

  static ceres::CostFunction* create(const TagPhotometricResidual& residual) {
    return new ceres::AutoDiffCostFunction<TagPhotometricResidual, 1, 7, 2>(
        new TagPhotometricResidual(residual));
  }

 private:
  TagPixelSample sample_;
  std::shared_ptr<const TagPattern> pattern_;
  double tag_size_m_;
  Pose T_tag_world_, T_body_cam_;
  double sigma_dn_;
};

}  // namespace fmc
