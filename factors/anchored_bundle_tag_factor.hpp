// anchored_bundle_tag: one tag corner seen by one camera of the rig from a
// pose in the odometry frame IR, through IR's world anchor: the tightly
// coupled form of the bundle measurement (Eq. 18-19 inside the window).
//   T_world_body = A T_IR_body,  A = T_world_IR = [R_z(yaw), p]
//   residual = S (pixel(T_cam_body T_world_body^-1 p_world) - observed)
// IR and the world frame are both gravity-aligned, so the anchor has four
// degrees of freedom (state kind world_anchor: [p, yaw]). The measurement is
// bundle_tag's (BundleTagMeasurement).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

#include "core/pose.hpp"
#include "factors/bundle_tag_factor.hpp"
#include "factors/factor_type.hpp"

namespace fmc {

// T_world_IR of an anchor state [x, y, z, yaw].
template <typename T>
void anchor_transform(const T* anchor, Eigen::Matrix<T, 3, 1>* p_world_IR,
                      Eigen::Quaternion<T>* q_world_IR) {
  using std::cos;
  using std::sin;
  *p_world_IR = Eigen::Matrix<T, 3, 1>(anchor[0], anchor[1], anchor[2]);
  const T half = anchor[3] / T(2);
  *q_world_IR = Eigen::Quaternion<T>(cos(half), T(0), T(0), sin(half));
}

Pose anchor_pose(const std::array<double, 4>& anchor);
// The anchor [p, yaw] nearest to T_world_IR: its translation and the yaw of
// its rotation (the tilt, zero between gravity-aligned frames, is dropped).
std::array<double, 4> anchor_from_pose(const Pose& T_world_IR);

struct AnchoredBundleTagResidual {
  explicit AnchoredBundleTagResidual(BundleTagCornerResidual corner) : corner_(std::move(corner)) {}

  template <typename T>
  bool operator()(const T* const pose, const T* const anchor, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_IR_body(pose);
    const Eigen::Map<const Eigen::Quaternion<T>> q_IR_body(pose + 3);
    Eigen::Matrix<T, 3, 1> p_world_IR;
    Eigen::Quaternion<T> q_world_IR;
    anchor_transform(anchor, &p_world_IR, &q_world_IR);
    const Eigen::Matrix<T, 3, 1> p_world_body = p_world_IR + q_world_IR * p_IR_body;
    return corner_.residual_at(p_world_body, Eigen::Quaternion<T>(q_world_IR * q_IR_body),
                               residual);
  }

 private:
  BundleTagCornerResidual corner_;
};

class AnchoredBundleTagFactor final : public FactorType {
 public:
  std::vector<StateKind> state_kinds() const override {
    return {StateKind::kPose, StateKind::kWorldAnchor};
  }
  int measurement_size() const override { return BundleTagMeasurement::kSize; }
  int residual_size() const override { return 2; }
  std::unique_ptr<ceres::CostFunction> create_cost(const FactorRecord& record) const override;
};

}  // namespace fmc
