#include "graph/solver/problem_builder.hpp"

namespace fmc {
namespace {

ceres::Problem::Options not_owning() {
  ceres::Problem::Options o;
  o.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  o.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  return o;
}

}  // namespace

ProblemBuilder::ProblemBuilder() : problem_(not_owning()) {}

bool ProblemBuilder::add_state(double* values, const StateKind& kind, bool constant) {
  if (problem_.HasParameterBlock(values)) return false;
  problem_.AddParameterBlock(values, kind.parameter_size, mutable_manifold(kind));
  if (constant) problem_.SetParameterBlockConstant(values);
  return true;
}

ceres::ResidualBlockId ProblemBuilder::add_factor(const FactorType& type,
                                                  const FactorRecord& record,
                                                  const std::vector<double*>& blocks,
                                                  const ceres::LossFunction* loss) {
  return add_cost(type.create_cost(record), blocks, loss);
}

ceres::ResidualBlockId ProblemBuilder::add_cost(std::unique_ptr<ceres::CostFunction> cost,
                                                const std::vector<double*>& blocks,
                                                const ceres::LossFunction* loss) {
  costs_.push_back(std::move(cost));
  return add_shared_cost(*costs_.back(), blocks, loss);
}

ceres::ResidualBlockId ProblemBuilder::add_shared_cost(const ceres::CostFunction& cost,
                                                       const std::vector<double*>& blocks,
                                                       const ceres::LossFunction* loss) {
  // Ceres' setters take non-const pointers; with ownership off it neither
  // modifies nor deletes them.
  return problem_.AddResidualBlock(const_cast<ceres::CostFunction*>(&cost),
                                   const_cast<ceres::LossFunction*>(loss), blocks);
}

}  // namespace fmc
