// One Ceres problem assembled from registered factors: the sliding window, the
// global pose graph and the tag solves each add their states by kind (the
// kind's manifold) and their factors as records through their registered
// types, and then choose how to solve. Costs are owned here, losses and
// manifolds by their callers and kinds.
#pragma once

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>

#include <memory>
#include <vector>

#include "factors/factor_type.hpp"

namespace fmc {

class ProblemBuilder {
 public:
  ProblemBuilder();
  ProblemBuilder(const ProblemBuilder&) = delete;
  ProblemBuilder& operator=(const ProblemBuilder&) = delete;

  // Adds `values` as a parameter block of `kind` unless it is in already;
  // returns whether it was added (a present block keeps its constness).
  bool add_state(double* values, const StateKind& kind, bool constant = false);
  bool has_state(const double* values) const { return problem_.HasParameterBlock(values); }

  // The cost of `record` by its registered `type`, on `blocks` (the values of
  // record.keys, in order) under `loss` (null: squared).
  ceres::ResidualBlockId add_factor(const FactorType& type, const FactorRecord& record,
                                    const std::vector<double*>& blocks,
                                    const ceres::LossFunction* loss);
  // A cost already made from a record (kept by the caller to be linearised
  // again, as the window's terms are) handed over to the problem.
  ceres::ResidualBlockId add_cost(std::unique_ptr<ceres::CostFunction> cost,
                                  const std::vector<double*>& blocks,
                                  const ceres::LossFunction* loss);
  // A cost that outlives the problem (the window's marginalisation prior).
  ceres::ResidualBlockId add_shared_cost(const ceres::CostFunction& cost,
                                         const std::vector<double*>& blocks,
                                         const ceres::LossFunction* loss);

  ceres::Problem& problem() { return problem_; }

 private:
  std::vector<std::unique_ptr<ceres::CostFunction>> costs_;  // outlive problem_
  ceres::Problem problem_;
};

}  // namespace fmc
