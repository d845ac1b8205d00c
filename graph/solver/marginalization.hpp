// Marginalisation for the sliding window (paper Sec. 3.2.3, Eq. 14's prior
// {r_p, H_p}): the factors touching the states to drop are linearised at the
// current estimate, their information H and gradient b over [kept; dropped]
// tangents reduced by the Schur complement
//   H* = H_kk - H_km H_mm^-1 H_mk,   b* = b_k - H_km H_mm^-1 b_m,
// and H* = J^T J, b* = J^T r0 give the prior on the kept states
//   r(x) = r0 + J (x [-] x0)
// with [-] each block's manifold Minus (Euclidean where it has none).
#pragma once

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/manifold.h>

#include <Eigen/Core>
#include <memory>
#include <vector>

namespace fmc {

// A residual block to be linearised: cost, optional loss, its parameter blocks.
struct MarginalizationTerm {
  const ceres::CostFunction* cost = nullptr;
  const ceres::LossFunction* loss = nullptr;
  std::vector<double*> parameters;
};

struct MarginalizationBlock {
  double* values = nullptr;
  int ambient_size = 0;
  const ceres::Manifold* manifold = nullptr;  // null: Euclidean
  bool drop = false;                          // marginalise this block
};

class MarginalizationPrior final : public ceres::CostFunction {
 public:
  // `blocks` lists every parameter block the terms use (each once);
  // `kept()` are those with drop == false, in the given order.
  MarginalizationPrior(const std::vector<MarginalizationTerm>& terms,
                       const std::vector<MarginalizationBlock>& blocks);

  const std::vector<double*>& kept() const { return kept_; }
  // The prior's information over the kept tangents (H* of the comment above).
  const Eigen::MatrixXd& information() const { return information_; }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  struct Kept {
    int ambient = 0, tangent = 0, offset = 0;  // offset into the stacked tangent
    const ceres::Manifold* manifold = nullptr;
    std::vector<double> linearization_point;
  };
  std::vector<Kept> blocks_;
  std::vector<double*> kept_;
  Eigen::MatrixXd jacobian_;  // J (rank x kept tangent)
  Eigen::VectorXd residual_;  // r0 (rank)
  Eigen::MatrixXd information_;
};

}  // namespace fmc
