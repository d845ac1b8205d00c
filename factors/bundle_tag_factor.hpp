// bundle_tag: one tag corner seen by one camera of the rig, against the world
// pose of the camera body (the Case 4 joint estimator's residual, and a
// factor for tightly coupled variants of the global graph).
//   residual = S (pixel(T_cam_body T_world_body^-1 p_world) - observed)
// through the camera's distortion model, S = I / sigma_px by default.
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/calibration.hpp"
#include "core/distortion.hpp"
#include "core/pose.hpp"
#include "factors/factor_type.hpp"

namespace fmc {

// What a bundle_tag record measures: a corner's pixel, the corner in the
// world (from the tag map), and the camera that saw it. Encoded (21 values):
// observed u, v; p_world (3); T_cam_body p (3), q (x,y,z,w); fx, fy, cx, cy;
// distortion model (0 none, 1 radtan, 2 equidistant); k (4).
struct BundleTagMeasurement {
  static constexpr int kSize = 21;
  Eigen::Vector2d observed = Eigen::Vector2d::Zero();
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Pose T_cam_body;
  Eigen::Vector4d intrinsics = Eigen::Vector4d::Zero();  // fx, fy, cx, cy
  DistortionModel distortion = DistortionModel::kNone;
  Eigen::Vector4d distortion_coeffs = Eigen::Vector4d::Zero();

  // The corner seen by `camera` (its intrinsics and distortion).
  static BundleTagMeasurement of(const Eigen::Vector2d& observed, const Eigen::Vector3d& p_world,
                                 const Pose& T_cam_body, const CameraCalibration& camera);
  std::vector<double> encode() const;
  // From kSize values; throws fmc::Error on a distortion code that is none
  // of the three.
  static BundleTagMeasurement decode(const std::vector<double>& values);
};

struct BundleTagCornerResidual {
  BundleTagCornerResidual(const BundleTagMeasurement& m, const Eigen::Matrix2d& whitening)
      : observed_(m.observed),
        p_world_(m.p_world),
        T_cam_body_(m.T_cam_body),
        intrinsics_(m.intrinsics),
        model_(m.distortion),
        k_(m.distortion_coeffs),
        whitening_(whitening) {}

  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_world_body(pose);
    const Eigen::Map<const Eigen::Quaternion<T>> q_world_body(pose + 3);
    return residual_at(Eigen::Matrix<T, 3, 1>(p_world_body), Eigen::Quaternion<T>(q_world_body),
                       residual);
  }

  // The whitened pixel error of the corner seen from the body at
  // T_world_body = [p_world_body, q_world_body].
  template <typename T>
  bool residual_at(const Eigen::Matrix<T, 3, 1>& p_world_body,
                   const Eigen::Quaternion<T>& q_world_body, T* residual) const {
    const Eigen::Matrix<T, 3, 1> p_body =
        q_world_body.conjugate() * (p_world_.cast<T>() - p_world_body);
    const Eigen::Matrix<T, 3, 1> p_cam = T_cam_body_.q.cast<T>() * p_body + T_cam_body_.p.cast<T>();
    if (p_cam.z() < T(1e-6)) return false;  // behind the camera: Ceres backs off
    const Eigen::Matrix<T, 2, 1> n(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z());
    const Eigen::Matrix<T, 2, 1> d = apply_distortion(model_, k_, n);
    const Eigen::Matrix<T, 2, 1> error(intrinsics_[0] * d.x() + intrinsics_[2] - observed_.x(),
                                       intrinsics_[1] * d.y() + intrinsics_[3] - observed_.y());
    Eigen::Map<Eigen::Matrix<T, 2, 1>> r(residual);
    r = whitening_.cast<T>() * error;
    return true;
  }

  static ceres::CostFunction* create(const BundleTagCornerResidual& residual) {
    return new ceres::AutoDiffCostFunction<BundleTagCornerResidual, 2, 7>(
        new BundleTagCornerResidual(residual));
  }

 private:
  Eigen::Vector2d observed_;
  Eigen::Vector3d p_world_;
  Pose T_cam_body_;
  Eigen::Vector4d intrinsics_;
  DistortionModel model_;
  Eigen::Vector4d k_;
  Eigen::Matrix2d whitening_;
};

class BundleTagFactor final : public FactorType {
 public:
  std::vector<StateKind> state_kinds() const override { return {StateKind::kPose}; }
  int measurement_size() const override { return BundleTagMeasurement::kSize; }
  int residual_size() const override { return 2; }
  std::unique_ptr<ceres::CostFunction> create_cost(const FactorRecord& record) const override;
};

}  // namespace fmc
