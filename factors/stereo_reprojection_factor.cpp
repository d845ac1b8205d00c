#include "factors/stereo_reprojection_factor.hpp"

#include <ceres/sized_cost_function.h>

namespace fmc {
namespace {

using Matrix37 = Eigen::Matrix<double, 3, 7, Eigen::RowMajor>;

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d S;
  S << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return S;
}

// d(R(q) v)/d[q_x, q_y, q_z, q_w] for Eigen's rotation of a vector by a
// (not necessarily unit) quaternion, R(q) v = v + 2 w (u x v) + 2 u x (u x v);
// with `conjugate`, of R(q)^T v (u -> -u).
Eigen::Matrix<double, 3, 4> rotate_jacobian(const Eigen::Quaterniond& q, const Eigen::Vector3d& v,
                                            bool conjugate) {
  const double w = q.w();
  const Eigen::Vector3d u = conjugate ? Eigen::Vector3d(-q.vec()) : Eigen::Vector3d(q.vec());
  Eigen::Matrix<double, 3, 4> J;
  J.leftCols<3>() = -2.0 * w * skew(v) + 2.0 * (u.dot(v) * Eigen::Matrix3d::Identity() +
                                                u * v.transpose() - 2.0 * v * u.transpose());
  if (conjugate) J.leftCols<3>() = -J.leftCols<3>().eval();
  J.col(3) = 2.0 * u.cross(v);
  return J;
}

// stereo_reprojection with analytic Jacobians (the autodiff version of the
// same residual was most of a window solve's time); checked against numeric
// differentiation by the registry's factor tests.
class StereoReprojectionCost final : public ceres::SizedCostFunction<2, 7, 7, 1> {
 public:
  StereoReprojectionCost(const StereoReprojectionMeasurement& m, const Eigen::Matrix2d& whitening)
      : whitening_(whitening),
        bearing_(m.anchor_bearing.x(), m.anchor_bearing.y(), 1.0),
        observed_(m.observed),
        T_imu_left_(m.T_left_imu.inverse()),
        T_cam_imu_(m.T_cam_imu) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> p_i(parameters[0]), p_j(parameters[1]);
    const Eigen::Map<const Eigen::Quaterniond> q_i(parameters[0] + 3), q_j(parameters[1] + 3);
    const double lambda = parameters[2][0];
    const Eigen::Vector3d x_anchor = T_imu_left_.q * (bearing_ / lambda) + T_imu_left_.p;
    const Eigen::Vector3d p_world = q_i * x_anchor + p_i;
    const Eigen::Vector3d d = p_world - p_j;
    const Eigen::Vector3d x_j = q_j.conjugate() * d;
    const Eigen::Vector3d p_cam = T_cam_imu_.q * x_j + T_cam_imu_.p;
    if (p_cam.z() < 1e-3) return false;
    const double iz = 1.0 / p_cam.z();
    Eigen::Map<Eigen::Vector2d> r(residuals);
    r = whitening_ * (Eigen::Vector2d(p_cam.x() * iz, p_cam.y() * iz) - observed_);
    if (jacobians == nullptr) return true;
    Eigen::Matrix<double, 2, 3> A;
    A << iz, 0.0, -p_cam.x() * iz * iz, 0.0, iz, -p_cam.y() * iz * iz;
    const Eigen::Matrix<double, 2, 3> A_imu_j = whitening_ * A * T_cam_imu_.q.toRotationMatrix();
    const Eigen::Matrix<double, 2, 3> A_world = A_imu_j * q_j.conjugate().toRotationMatrix();
    if (jacobians[0] != nullptr) {
      Matrix37 J;
      J.leftCols<3>().setIdentity();
      J.rightCols<4>() = rotate_jacobian(q_i, x_anchor, false);
      Eigen::Map<Eigen::Matrix<double, 2, 7, Eigen::RowMajor>> out(jacobians[0]);
      out = A_world * J;
    }
    if (jacobians[1] != nullptr) {
      Matrix37 J;
      J.leftCols<3>() = -q_j.conjugate().toRotationMatrix();
      J.rightCols<4>() = rotate_jacobian(q_j, d, true);
      Eigen::Map<Eigen::Matrix<double, 2, 7, Eigen::RowMajor>> out(jacobians[1]);
      out = A_imu_j * J;
    }
    if (jacobians[2] != nullptr) {
      const Eigen::Vector3d dx = q_i * (T_imu_left_.q * (-bearing_ / (lambda * lambda)));
      Eigen::Map<Eigen::Vector2d> out(jacobians[2]);
      out = A_world * dx;
    }
    return true;
  }

 private:
  Eigen::Matrix2d whitening_;
  Eigen::Vector3d bearing_;
  Eigen::Vector2d observed_;
  Pose T_imu_left_, T_cam_imu_;
};

Pose pose_at(const std::vector<double>& m, std::size_t at) {
  return Pose(Eigen::Vector3d(m[at], m[at + 1], m[at + 2]),
              Eigen::Quaterniond(m[at + 6], m[at + 3], m[at + 4], m[at + 5]));
}

void append_pose(std::vector<double>* m, const Pose& T) {
  m->insert(m->end(), {T.p.x(), T.p.y(), T.p.z(), T.q.x(), T.q.y(), T.q.z(), T.q.w()});
}

}  // namespace

std::vector<double> StereoReprojectionMeasurement::encode() const {
  std::vector<double> m = {anchor_bearing.x(), anchor_bearing.y(), observed.x(), observed.y()};
  append_pose(&m, T_left_imu);
  append_pose(&m, T_cam_imu);
  return m;
}

StereoReprojectionMeasurement StereoReprojectionMeasurement::decode(const std::vector<double>& m) {
  StereoReprojectionMeasurement out;
  out.anchor_bearing = Eigen::Vector2d(m[0], m[1]);
  out.observed = Eigen::Vector2d(m[2], m[3]);
  out.T_left_imu = pose_at(m, 4);
  out.T_cam_imu = pose_at(m, 11);
  return out;
}

StereoReprojectionResidual::StereoReprojectionResidual(const StereoReprojectionMeasurement& m,
                                                       const Eigen::Matrix2d& whitening)
    : bearing_(m.anchor_bearing.x(), m.anchor_bearing.y(), 1.0),
      observed_(m.observed),
      T_imu_left_(m.T_left_imu.inverse()),
      T_cam_imu_(m.T_cam_imu),
      whitening_(whitening) {}

std::unique_ptr<ceres::CostFunction> StereoReprojectionFactor::create_cost(
    const FactorRecord& record) const {
  validate_record(*this, record);
  return std::make_unique<StereoReprojectionCost>(
      StereoReprojectionMeasurement::decode(record.measurement), whitening_matrix<2>(record));
}

std::unique_ptr<ceres::CostFunction> StereoDepthFactor::create_cost(
    const FactorRecord& record) const {
  validate_record(*this, record);
  return std::make_unique<ceres::AutoDiffCostFunction<StereoReprojectionResidual, 2, 1>>(
      new StereoReprojectionResidual(StereoReprojectionMeasurement::decode(record.measurement),
                                     whitening_matrix<2>(record)));
}

}  // namespace fmc
