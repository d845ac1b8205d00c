#include "factors/pose_factors.hpp"

#include "factors/quaternion_algebra.hpp"

namespace fmc {
namespace {

Eigen::Quaterniond measured_quaternion(const FactorRecord& record) {
  const auto& m = record.measurement;
  return Eigen::Quaterniond(m[6], m[3], m[4], m[5]).normalized();
}

using Jacobian67 = Eigen::Matrix<double, 6, 7, Eigen::RowMajor>;

}  // namespace

bool RelativePoseCost::Evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_k(parameters[0]), p_k1(parameters[1]);
  const Eigen::Map<const Eigen::Quaterniond> q_k(parameters[0] + 3), q_k1(parameters[1] + 3);
  const Eigen::Vector3d v = p_k1 - p_k;
  const Eigen::Quaterniond dq_inv = dq_.conjugate();
  const Eigen::Quaterniond a = dq_inv * q_k.conjugate();  // error = a * q_k1
  Eigen::Matrix<double, 6, 1> r;
  r.head<3>() = q_k.conjugate() * v - dp_;
  r.tail<3>() = 2.0 * (a * q_k1).vec();
  Eigen::Map<Eigen::Matrix<double, 6, 1>> whitened(residuals);
  whitened = whitening_ * r;
  if (jacobians == nullptr) return true;
  if (jacobians[0] != nullptr) {
    Jacobian67 J = Jacobian67::Zero();
    const Eigen::Matrix3d R_k_T = q_k.conjugate().toRotationMatrix();
    J.block<3, 3>(0, 0) = -R_k_T;
    J.block<3, 4>(0, 3) = rotate_inverse_jacobian(q_k, v);
    // vec(dq^-1 * conj(q_k) * q_k1) = [left(dq^-1) right(q_k1) conj] q_k
    J.block<3, 4>(3, 3) =
        2.0 *
        (quaternion_left(dq_inv) * quaternion_right(q_k1) * conjugation_matrix()).topRows<3>();
    Eigen::Map<Jacobian67> jacobian(jacobians[0]);
    jacobian = whitening_ * J;
  }
  if (jacobians[1] != nullptr) {
    Jacobian67 J = Jacobian67::Zero();
    J.block<3, 3>(0, 0) = q_k.conjugate().toRotationMatrix();
    J.block<3, 4>(3, 3) = 2.0 * quaternion_left(a).topRows<3>();
    Eigen::Map<Jacobian67> jacobian(jacobians[1]);
    jacobian = whitening_ * J;
  }
  return true;
}

bool AbsolutePoseCost::Evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_k(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_k(parameters[0] + 3);
  const Eigen::Quaterniond q_inv = q_.conjugate();
  Eigen::Matrix<double, 6, 1> r;
  r.head<3>() = p_k - p_;
  r.tail<3>() = 2.0 * (q_inv * q_k).vec();
  Eigen::Map<Eigen::Matrix<double, 6, 1>> whitened(residuals);
  whitened = whitening_ * r;
  if (jacobians != nullptr && jacobians[0] != nullptr) {
    Jacobian67 J = Jacobian67::Zero();
    J.block<3, 3>(0, 0).setIdentity();
    J.block<3, 4>(3, 3) = 2.0 * quaternion_left(q_inv).topRows<3>();
    Eigen::Map<Jacobian67> jacobian(jacobians[0]);
    jacobian = whitening_ * J;
  }
  return true;
}

std::unique_ptr<ceres::CostFunction> RelativePoseFactor::create_cost(
    const FactorRecord& record) const {
  validate_record(*this, record);
  const Eigen::Vector3d dp(record.measurement[0], record.measurement[1], record.measurement[2]);
  return std::make_unique<RelativePoseCost>(dp, measured_quaternion(record),
                                            whitening_matrix<6>(record));
}

std::unique_ptr<ceres::CostFunction> AbsolutePoseFactor::create_cost(
    const FactorRecord& record) const {
  validate_record(*this, record);
  const Eigen::Vector3d p(record.measurement[0], record.measurement[1], record.measurement[2]);
  return std::make_unique<AbsolutePoseCost>(p, measured_quaternion(record),
                                            whitening_matrix<6>(record));
}

}  // namespace fmc
