// The interface of a factor plugin: what states it ties, the sizes of its
// measurement and residual, and how a record becomes a Ceres cost.
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "factors/factor_record.hpp"

namespace fmc {

class FactorType {
 public:
  // A measurement or residual size that each record sets (a marginalisation
  // prior's rank, a tag's pixel count).
  static constexpr int kVariableSize = -1;

  virtual ~FactorType() = default;
  // The kinds of the states it ties, in record.keys' order (empty for a type
  // of variable arity).
  virtual std::vector<StateKind> state_kinds() const = 0;
  virtual int measurement_size() const = 0;
  virtual int residual_size() const = 0;
  // Whether a record lists its own states, of any number and kinds (the
  // marginalisation prior); its cost then needs their kinds (create_cost_on).
  virtual bool variable_arity() const { return false; }
  // The cost of `record`; its parameter blocks follow record.keys in order.
  // Throws fmc::Error when the record's sizes do not fit this type.
  virtual std::unique_ptr<ceres::CostFunction> create_cost(const FactorRecord& record) const = 0;
  // The cost of `record` on states of `kinds` (record.keys' kinds, in order):
  // what a type of variable arity needs; the others ignore the kinds.
  virtual std::unique_ptr<ceres::CostFunction> create_cost_on(
      const FactorRecord& record, const std::vector<StateKind>& kinds) const {
    (void)kinds;
    return create_cost(record);
  }
};

// Checks record sizes against `type` (keys, measurement, sqrt-information;
// a variable-size residual takes one scalar sqrt-information).
void validate_record(const FactorType& type, const FactorRecord& record);

// sqrt(weight) * S as a fixed-size matrix, from a validated record.
template <int N>
Eigen::Matrix<double, N, N> whitening_matrix(const FactorRecord& record) {
  Eigen::Matrix<double, N, N> S = Eigen::Map<const Eigen::Matrix<double, N, N, Eigen::RowMajor>>(
      record.sqrt_information.data());
  return std::sqrt(record.weight) * S;
}

// Row-major identity of size n, the default sqrt-information.
std::vector<double> identity_sqrt_information(int n);

}  // namespace fmc
