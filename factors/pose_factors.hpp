// The factors of the global pose graph (paper Sec. 3.4):
//   relative_pose (Eq. 24): odometry motion between consecutive nodes,
//   absolute_pose (Eq. 25): a tag-derived world pose of one node.
// Both residuals are 6-vectors [position; rotation] with the rotation error
// 2 vec(q_meas^-1 q_est) (= the rotation vector to first order). The costs
// have analytic Jacobians (pose_factors.cpp); the templated residuals below
// are the same maths for autodiff, kept as the reference the tests compare to.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "factors/factor_type.hpp"

namespace fmc {

// Measurement: T_k_k+1 = (T_IR_k)^-1 T_IR_k+1 as [dp (3), dq (x,y,z,w)].
// Residual: [R_k^T (p_k+1 - p_k) - dp; 2 vec(dq^-1 q_k^-1 q_k+1)]. (Eq. 24 as
// printed has p_k - p_k+1 in its second term; the sign there is a typo.)
struct RelativePoseResidual {
  RelativePoseResidual(const Eigen::Vector3d& dp, const Eigen::Quaterniond& dq,
                       const Eigen::Matrix<double, 6, 6>& whitening)
      : dp_(dp), dq_(dq), whitening_(whitening) {}

  template <typename T>
  bool operator()(const T* const pose_k, const T* const pose_k1, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_k(pose_k), p_k1(pose_k1);
    const Eigen::Map<const Eigen::Quaternion<T>> q_k(pose_k + 3), q_k1(pose_k1 + 3);
    const Eigen::Quaternion<T> q_k_inv = q_k.conjugate();
    Eigen::Matrix<T, 6, 1> r;
    r.template head<3>() = q_k_inv * (p_k1 - p_k) - dp_.cast<T>();
    const Eigen::Quaternion<T> dq_err = dq_.cast<T>().conjugate() * (q_k_inv * q_k1);
    r.template tail<3>() = T(2.0) * dq_err.vec();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> whitened(residual);
    whitened = whitening_.cast<T>() * r;
    return true;
  }

 private:
  Eigen::Vector3d dp_;
  Eigen::Quaterniond dq_;
  Eigen::Matrix<double, 6, 6> whitening_;
};

// Measurement: T_world_k as [p (3), q (x,y,z,w)]. Residual: [p_k - p; 2 vec(q^-1 q_k)].
struct AbsolutePoseResidual {
  AbsolutePoseResidual(const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                       const Eigen::Matrix<double, 6, 6>& whitening)
      : p_(p), q_(q), whitening_(whitening) {}

  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_k(pose);
    const Eigen::Map<const Eigen::Quaternion<T>> q_k(pose + 3);
    Eigen::Matrix<T, 6, 1> r;
    r.template head<3>() = p_k - p_.cast<T>();
    r.template tail<3>() = T(2.0) * (q_.cast<T>().conjugate() * q_k).vec();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> whitened(residual);
    whitened = whitening_.cast<T>() * r;
    return true;
  }

 private:
  Eigen::Vector3d p_;
  Eigen::Quaterniond q_;
  Eigen::Matrix<double, 6, 6> whitening_;
};

// Eq. 24 with analytic Jacobians.
class RelativePoseCost final : public ceres::SizedCostFunction<6, 7, 7> {
 public:
  RelativePoseCost(const Eigen::Vector3d& dp, const Eigen::Quaterniond& dq,
                   const Eigen::Matrix<double, 6, 6>& whitening)
      : dp_(dp), dq_(dq), whitening_(whitening) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Vector3d dp_;
  Eigen::Quaterniond dq_;
  Eigen::Matrix<double, 6, 6> whitening_;
};

// Eq. 25 with analytic Jacobians.
class AbsolutePoseCost final : public ceres::SizedCostFunction<6, 7> {
 public:
  AbsolutePoseCost(const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                   const Eigen::Matrix<double, 6, 6>& whitening)
      : p_(p), q_(q), whitening_(whitening) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Vector3d p_;
  Eigen::Quaterniond q_;
  Eigen::Matrix<double, 6, 6> whitening_;
};

class RelativePoseFactor final : public FactorType {
 public:
  std::vector<StateKind> state_kinds() const override {
    return {StateKind::kPose, StateKind::kPose};
  }
  int measurement_size() const override { return 7; }
  int residual_size() const override { return 6; }
  std::unique_ptr<ceres::CostFunction> create_cost(const FactorRecord& record) const override;
};

class AbsolutePoseFactor final : public FactorType {
 public:
  std::vector<StateKind> state_kinds() const override { return {StateKind::kPose}; }
  int measurement_size() const override { return 7; }
  int residual_size() const override { return 6; }
  std::unique_ptr<ceres::CostFunction> create_cost(const FactorRecord& record) const override;
};

}  // namespace fmc
