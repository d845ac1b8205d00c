// Weight policies set a factor group's weight (omega in Eq. 23) and decide
// whether its records use their measurements' own covariances.
#pragma once

#include <string>

namespace fmc {

// Per-group figures from the last solve, for adaptive policies.
struct GroupDiagnostics {
  std::string group;
  int residual_blocks = 0;
  int residual_dimension = 0;
  double weighted_cost = 0.0;  // sum of robustified, weighted costs
  double chi_square = 0.0;     // sum of squared whitened residuals, unweighted
};

class WeightPolicy {
 public:
  virtual ~WeightPolicy() = default;
  // The group weight omega that scales the robustified cost.
  virtual double weight() const = 0;
  // True when records carry sqrt-information from their measurement's
  // covariance rather than from the factor's configured sigma.
  virtual bool uses_measurement_covariance() const { return false; }
  // True when update() needs the group's diagnostics after every solve.
  virtual bool wants_diagnostics() const { return false; }
  // Called between solves; returns true when the weight changed.
  virtual bool update(const GroupDiagnostics& /*diagnostics*/) { return false; }
};

// The paper's scheme: a constant weight (0.1 for SVIO, 0.9 for ATM).
class FixedWeightPolicy final : public WeightPolicy {
 public:
  explicit FixedWeightPolicy(double value) : value_(value) {}
  double weight() const override { return value_; }

 private:
  double value_;
};

// Information from each measurement's covariance, the group weight a constant
// scale (1 makes the cost a proper negative log-likelihood).
class CovarianceWeightPolicy final : public WeightPolicy {
 public:
  explicit CovarianceWeightPolicy(double scale) : scale_(scale) {}
  double weight() const override { return scale_; }
  bool uses_measurement_covariance() const override { return true; }

 private:
  double scale_;
};

}  // namespace fmc
