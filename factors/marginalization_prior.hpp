// marginalization_prior: what the sliding window keeps of the states it
// marginalises (paper Sec. 3.2.3, Eq. 14's prior {r_p, H_p}) as a linear
// residual on the kept states
//   r(x) = s (r0 + J (x [-] x0)),
// [-] each state kind's manifold Minus (Euclidean where it has none), x0 the
// linearisation point, s = sqrt(weight) times the record's scalar
// sqrt-information (r0 and J come whitened: s is 1 in the window). A record
// lists its own states, of any number and kinds (variable arity); the
// linearisation that makes one is graph/solver/marginalization.hpp.
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "factors/factor_type.hpp"

namespace fmc {

// The record's measurement: [rank, x0 of each state (its parameter block),
// J row-major (rank x the states' tangent sizes summed), r0 (rank)].
struct MarginalizationPriorMeasurement {
  std::vector<std::vector<double>> linearization_points;  // per state, in record.keys' order
  Eigen::MatrixXd jacobian;                               // J
  Eigen::VectorXd residual;                               // r0

  std::vector<double> encode() const;
  // Throws fmc::Error when the values do not fit states of `kinds`.
  static MarginalizationPriorMeasurement decode(const std::vector<double>& values,
                                                const std::vector<StateKind>& kinds);
};

class MarginalizationPriorCost final : public ceres::CostFunction {
 public:
  MarginalizationPriorCost(MarginalizationPriorMeasurement measurement,
                           const std::vector<StateKind>& kinds, double scale);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  struct Block {
    int ambient = 0, tangent = 0, offset = 0;  // offset into the stacked tangent
    const ceres::Manifold* manifold = nullptr;
  };
  std::vector<Block> blocks_;
  MarginalizationPriorMeasurement measurement_;  // J and r0 scaled by s
};

class MarginalizationPriorFactor final : public FactorType {
 public:
  std::vector<StateKind> state_kinds() const override { return {}; }
  int measurement_size() const override { return kVariableSize; }
  int residual_size() const override { return kVariableSize; }
  bool variable_arity() const override { return true; }
  // Throws: the prior's cost needs its states' kinds (create_cost_on).
  std::unique_ptr<ceres::CostFunction> create_cost(const FactorRecord& record) const override;
  std::unique_ptr<ceres::CostFunction> create_cost_on(
      const FactorRecord& record, const std::vector<StateKind>& kinds) const override;
};

}  // namespace fmc
