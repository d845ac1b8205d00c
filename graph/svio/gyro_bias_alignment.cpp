#include "graph/svio/gyro_bias_alignment.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "core/error.hpp"
#include "core/so3.hpp"

namespace fmc {

GyroBiasAlignment align_gyro_bias(std::vector<ImuPreintegrator>* pre,
                                  const std::vector<Eigen::Quaterniond>& q_vision, int iterations) {
  if (pre->size() != q_vision.size() || pre->empty())
    throw Error("gyro bias alignment: need one vision rotation per preintegration");
  GyroBiasAlignment out;
  out.gyro_bias = pre->front().gyro_bias();
  for (int it = 0; it < iterations; ++it) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < pre->size(); ++k) {
      const ImuPreintegrator& p = (*pre)[k];
      const Eigen::Matrix3d J = p.jacobian().block<3, 3>(3, 12);  // d theta / d b_g
      // Residual at dbg = 0: log(Delta q^-1 q_vis), the rotation the bias must explain.
      const Eigen::Vector3d r = log_so3(p.delta_q().conjugate() * q_vision[k]);
      A += J.transpose() * J;
      b += J.transpose() * r;
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A);
    out.observable =
        es.eigenvalues().minCoeff() > 1e-9 * std::max(1.0, es.eigenvalues().maxCoeff());
    if (!out.observable) break;
    out.gyro_bias += A.ldlt().solve(b);
    for (auto& p : *pre) p.repropagate(p.accel_bias(), out.gyro_bias);
  }
  double sum = 0.0;
  for (std::size_t k = 0; k < pre->size(); ++k)
    sum += log_so3((*pre)[k].delta_q().conjugate() * q_vision[k]).squaredNorm();
  out.rms_rotation_error_rad = std::sqrt(sum / static_cast<double>(pre->size()));
  return out;
}

}  // namespace fmc
