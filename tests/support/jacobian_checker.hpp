// Checks a cost function's Jacobians against central differences taken
// through each parameter block's manifold (OKVIS2-style): the analytic or
// autodiff ambient Jacobian times PlusJacobian must equal
//   (r(x [+] h e_i) - r(x [+] -h e_i)) / 2h   for every tangent direction e_i.
#pragma once

#include <ceres/cost_function.h>
#include <ceres/manifold.h>

#include <Eigen/Core>
#include <vector>

namespace fmc::test {

struct JacobianComparison {
  double max_abs_error = 0.0;
  double max_entry = 0.0;  // largest |entry| of the numeric Jacobians, for scale
};

// `manifolds[i]` may be null for a Euclidean block.
inline JacobianComparison compare_jacobians(const ceres::CostFunction& cost,
                                            const std::vector<double*>& blocks,
                                            const std::vector<const ceres::Manifold*>& manifolds,
                                            double step = 1e-6) {
  const int m = cost.num_residuals();
  const auto& sizes = cost.parameter_block_sizes();
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> ambient(
      blocks.size());
  std::vector<double*> jacobian_ptrs(blocks.size());
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    ambient[i].resize(m, sizes[i]);
    jacobian_ptrs[i] = ambient[i].data();
  }
  Eigen::VectorXd residual(m);
  cost.Evaluate(blocks.data(), residual.data(), jacobian_ptrs.data());

  JacobianComparison out;
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const ceres::Manifold* manifold = manifolds[i];
    const int ambient_size = sizes[i];
    const int tangent = manifold ? manifold->TangentSize() : ambient_size;
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> plus_jacobian(
        ambient_size, tangent);
    if (manifold) {
      manifold->PlusJacobian(blocks[i], plus_jacobian.data());
    } else {
      plus_jacobian.setIdentity();
    }
    const Eigen::MatrixXd analytic = ambient[i] * plus_jacobian;
    const std::vector<double> original(blocks[i], blocks[i] + ambient_size);
    for (int d = 0; d < tangent; ++d) {
      Eigen::VectorXd delta = Eigen::VectorXd::Zero(tangent);
      Eigen::VectorXd r_plus(m), r_minus(m);
      for (const double sign : {1.0, -1.0}) {
        delta[d] = sign * step;
        std::vector<double> moved(ambient_size);
        if (manifold) {
          manifold->Plus(original.data(), delta.data(), moved.data());
        } else {
          for (int k = 0; k < ambient_size; ++k) moved[k] = original[k] + delta[k];
        }
        std::copy(moved.begin(), moved.end(), blocks[i]);
        cost.Evaluate(blocks.data(), sign > 0 ? r_plus.data() : r_minus.data(), nullptr);
      }
      std::copy(original.begin(), original.end(), blocks[i]);
      const Eigen::VectorXd numeric = (r_plus - r_minus) / (2.0 * step);
      out.max_abs_error =
          std::max(out.max_abs_error, (numeric - analytic.col(d)).cwiseAbs().maxCoeff());
      out.max_entry = std::max(out.max_entry, numeric.cwiseAbs().maxCoeff());
    }
  }
  return out;
}

}  // namespace fmc::test
