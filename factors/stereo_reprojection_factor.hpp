// The visual factors of the sliding window (paper Eq. 16-17). A landmark is
// its bearing in the left camera of its anchor keyframe i and an inverse
// depth lambda; observed in camera c of keyframe j it gives
//   r = S (pi(T_c_imu T_IR_imu_j^-1 T_IR_imu_i T_imu_l (b_i / lambda)) - z_j),
// pi(x) = (x/z, y/z), b_i = (u, v, 1), S = focal / sigma_px (pixels).
//   stereo_reprojection: states (pose i, pose j, inverse depth), j != i;
//   stereo_depth: the anchor's own right-camera observation, states (inverse
//                 depth): the pose cancels, only the extrinsics remain.
// Measurement: StereoReprojectionMeasurement below.
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Geometry>

#include "core/pose.hpp"
#include "factors/factor_type.hpp"

namespace fmc {

// What a stereo_reprojection or stereo_depth record measures: the
// landmark's bearing b_i in the anchor's left camera, its observation z_j in
// camera c (normalized image coordinates), and the extrinsics. Encoded (18
// values): b_i (2), z_j (2), T_l_imu p, q_xyzw (7), T_c_imu (7).
struct StereoReprojectionMeasurement {
  static constexpr int kSize = 18;
  Eigen::Vector2d anchor_bearing = Eigen::Vector2d::Zero();
  Eigen::Vector2d observed = Eigen::Vector2d::Zero();
  Pose T_left_imu, T_cam_imu;

  std::vector<double> encode() const;
  // From kSize values (FactorType::create_cost checks the size first).
  static StereoReprojectionMeasurement decode(const std::vector<double>& values);
};

struct StereoReprojectionResidual {
  StereoReprojectionResidual(const StereoReprojectionMeasurement& m,
                             const Eigen::Matrix2d& whitening);

  // The landmark in the anchor IMU frame, from its inverse depth.
  template <typename T>
  Eigen::Matrix<T, 3, 1> point_in_anchor(const T& inverse_depth) const {
    const Eigen::Matrix<T, 3, 1> in_left = bearing_.cast<T>() / inverse_depth;
    return T_imu_left_.q.cast<T>() * in_left + T_imu_left_.p.cast<T>();
  }

  template <typename T>
  bool project(const Eigen::Matrix<T, 3, 1>& p_imu_j, T* residual) const {
    const Eigen::Matrix<T, 3, 1> p_cam = T_cam_imu_.q.cast<T>() * p_imu_j + T_cam_imu_.p.cast<T>();
    if (p_cam.z() < T(1e-3)) return false;
    const Eigen::Matrix<T, 2, 1> error(p_cam.x() / p_cam.z() - T(observed_.x()),
                                       p_cam.y() / p_cam.z() - T(observed_.y()));
    Eigen::Map<Eigen::Matrix<T, 2, 1>> r(residual);
    r = whitening_.cast<T>() * error;
    return true;
  }

  // stereo_reprojection
  template <typename T>
  bool operator()(const T* const pose_i, const T* const pose_j, const T* const inverse_depth,
                  T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_i(pose_i), p_j(pose_j);
    const Eigen::Map<const Eigen::Quaternion<T>> q_i(pose_i + 3), q_j(pose_j + 3);
    const Eigen::Matrix<T, 3, 1> p_world = q_i * point_in_anchor(inverse_depth[0]) + p_i;
    return project<T>(q_j.conjugate() * (p_world - p_j), residual);
  }

  // stereo_depth
  template <typename T>
  bool operator()(const T* const inverse_depth, T* residual) const {
    return project<T>(point_in_anchor(inverse_depth[0]), residual);
  }

 private:
  Eigen::Vector3d bearing_;
  Eigen::Vector2d observed_;
  Pose T_imu_left_, T_cam_imu_;
  Eigen::Matrix2d whitening_;
};

class StereoReprojectionFactor final : public FactorType {
 public:
  std::vector<StateKind> state_kinds() const override {
    return {StateKind::kPose, StateKind::kPose, StateKind::kInverseDepth};
  }
  int measurement_size() const override { return StereoReprojectionMeasurement::kSize; }
  int residual_size() const override { return 2; }
  std::unique_ptr<ceres::CostFunction> create_cost(const FactorRecord& record) const override;
};

class StereoDepthFactor final : public FactorType {
 public:
  std::vector<StateKind> state_kinds() const override { return {StateKind::kInverseDepth}; }
  int measurement_size() const override { return StereoReprojectionMeasurement::kSize; }
  int residual_size() const override { return 2; }
  std::unique_ptr<ceres::CostFunction> create_cost(const FactorRecord& record) const override;
};

}  // namespace fmc
