#include "factors/marginalization_prior.hpp"

#include <cmath>
#include <string>

#include "core/error.hpp"

namespace fmc {
namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

int tangent_size(const std::vector<StateKind>& kinds) {
  int n = 0;
  for (const StateKind& k : kinds) n += k.tangent_size;
  return n;
}

}  // namespace

std::vector<double> MarginalizationPriorMeasurement::encode() const {
  std::vector<double> out;
  out.push_back(static_cast<double>(residual.size()));
  for (const auto& x0 : linearization_points) out.insert(out.end(), x0.begin(), x0.end());
  for (int r = 0; r < jacobian.rows(); ++r)
    for (int c = 0; c < jacobian.cols(); ++c) out.push_back(jacobian(r, c));
  out.insert(out.end(), residual.data(), residual.data() + residual.size());
  return out;
}

MarginalizationPriorMeasurement MarginalizationPriorMeasurement::decode(
    const std::vector<double>& values, const std::vector<StateKind>& kinds) {
  if (values.empty()) throw Error("marginalization_prior: empty measurement");
  const double rank_value = values[0];
  const int tangent = tangent_size(kinds);
  if (!(rank_value >= 1.0 && rank_value <= tangent) || rank_value != std::floor(rank_value))
    throw Error("marginalization_prior: rank " + std::to_string(rank_value) + " outside 1.." +
                std::to_string(tangent) + " (the states' tangent size)");
  const int rank = static_cast<int>(rank_value);
  std::size_t ambient = 0;
  for (const StateKind& k : kinds) ambient += static_cast<std::size_t>(k.parameter_size);
  const std::size_t expected = 1 + ambient + static_cast<std::size_t>(rank) * (tangent + 1);
  if (values.size() != expected)
    throw Error("marginalization_prior: expects " + std::to_string(expected) +
                " measurement values for its states, has " + std::to_string(values.size()));
  MarginalizationPriorMeasurement m;
  std::size_t at = 1;
  for (const StateKind& k : kinds) {
    m.linearization_points.emplace_back(values.begin() + static_cast<long>(at),
                                        values.begin() + static_cast<long>(at) + k.parameter_size);
    at += static_cast<std::size_t>(k.parameter_size);
  }
  m.jacobian.resize(rank, tangent);
  for (int r = 0; r < rank; ++r)
    for (int c = 0; c < tangent; ++c) m.jacobian(r, c) = values[at++];
  m.residual.resize(rank);
  for (int r = 0; r < rank; ++r) m.residual[r] = values[at++];
  return m;
}

MarginalizationPriorCost::MarginalizationPriorCost(MarginalizationPriorMeasurement measurement,
                                                   const std::vector<StateKind>& kinds,
                                                   double scale)
    : measurement_(std::move(measurement)) {
  if (measurement_.linearization_points.size() != kinds.size())
    throw Error("marginalization_prior: " + std::to_string(kinds.size()) + " states but " +
                std::to_string(measurement_.linearization_points.size()) + " linearisation points");
  int offset = 0;
  for (const StateKind& k : kinds) {
    blocks_.push_back({k.parameter_size, k.tangent_size, offset, k.manifold});
    offset += k.tangent_size;
  }
  if (scale != 1.0) {
    measurement_.jacobian *= scale;
    measurement_.residual *= scale;
  }
  set_num_residuals(static_cast<int>(measurement_.residual.size()));
  for (const Block& b : blocks_) mutable_parameter_block_sizes()->push_back(b.ambient);
}

bool MarginalizationPriorCost::Evaluate(double const* const* parameters, double* residuals,
                                        double** jacobians) const {
  const Eigen::MatrixXd& J0 = measurement_.jacobian;
  Eigen::VectorXd dx(J0.cols());
  for (std::size_t i = 0; i < blocks_.size(); ++i) {
    const Block& b = blocks_[i];
    const std::vector<double>& x0 = measurement_.linearization_points[i];
    if (b.manifold) {
      if (!b.manifold->Minus(parameters[i], x0.data(), dx.data() + b.offset)) return false;
    } else {
      for (int j = 0; j < b.ambient; ++j)
        dx[b.offset + j] = parameters[i][j] - x0[static_cast<std::size_t>(j)];
    }
  }
  Eigen::Map<Eigen::VectorXd>(residuals, num_residuals()) = measurement_.residual + J0 * dx;
  if (jacobians == nullptr) return true;
  for (std::size_t i = 0; i < blocks_.size(); ++i) {
    if (jacobians[i] == nullptr) continue;
    const Block& b = blocks_[i];
    Eigen::Map<RowMajor> J(jacobians[i], num_residuals(), b.ambient);
    if (b.manifold) {
      RowMajor minus(b.tangent, b.ambient);  // d(x [-] x0) / dx
      if (!b.manifold->MinusJacobian(parameters[i], minus.data())) return false;
      J = J0.middleCols(b.offset, b.tangent) * minus;
    } else {
      J = J0.middleCols(b.offset, b.tangent);
    }
  }
  return true;
}

std::unique_ptr<ceres::CostFunction> MarginalizationPriorFactor::create_cost(
    const FactorRecord& record) const {
  throw Error("factor record of type '" + record.type +
              "': a marginalisation prior's cost needs the kinds of its states");
}

std::unique_ptr<ceres::CostFunction> MarginalizationPriorFactor::create_cost_on(
    const FactorRecord& record, const std::vector<StateKind>& kinds) const {
  validate_record(*this, record);
  if (kinds.size() != record.keys.size())
    throw Error("factor record of type '" + record.type +
                "': " + std::to_string(record.keys.size()) + " states but " +
                std::to_string(kinds.size()) + " kinds");
  return std::make_unique<MarginalizationPriorCost>(
      MarginalizationPriorMeasurement::decode(record.measurement, kinds), kinds,
      std::sqrt(record.weight) * record.sqrt_information[0]);
}

}  // namespace fmc
