// Weight policies set a factor group's weight (omega in Eq. 23) and decide
// whether its records use their measurements' own covariances.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>

namespace fmc {

// Per-group figures from the last solve, for adaptive policies.
struct GroupDiagnostics {
  std::string group;
  int residual_blocks = 0;
  int residual_dimension = 0;
  double weighted_cost = 0.0;  // sum of robustified, weighted costs
  double chi_square = 0.0;     // sum of squared whitened residuals, unweighted
  // The group's redundancy r = n - tr(H_g), H the hat matrix of the weighted
  // least-squares problem: the chi-square expected of the group when its
  // weight is right (sums to m - u over the groups); < 0 when not computed.
  double redundancy = -1.0;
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

// Residual-driven weights (variance component estimation, iterated between
// solves): a group's chi-square over its redundancy estimates its variance
// factor s^2, and omega -> 1 / s^2, damped in the log
// by `rate` and held within [min, max]. On identity information this learns
// each group's noise level from the data; on covariance information
// (`covariance: true`) it rescales covariances that are over- or
// under-confident.
class ResidualWeightPolicy final : public WeightPolicy {
 public:
  struct Settings {
    double initial = 1.0;
    double min = 1e-3, max = 1e6;
    double rate = 0.5;             // 1: jump to the estimate, smaller: damped
    double min_redundancy = 10.0;  // below it the chi-square says too little: kept
    bool covariance = false;
  };
  explicit ResidualWeightPolicy(const Settings& s) : settings_(s), weight_(s.initial) {}
  double weight() const override { return weight_; }
  bool uses_measurement_covariance() const override { return settings_.covariance; }
  bool wants_diagnostics() const override { return true; }
  bool update(const GroupDiagnostics& d) override {
    if (!(d.redundancy >= settings_.min_redundancy) || !(d.chi_square > 0.0)) return false;
    // Forstner: s^2 = omega chi^2 / r, omega_next = omega / s^2 = r / chi^2.
    const double target = d.redundancy / d.chi_square;
    const double next =
        std::exp((1.0 - settings_.rate) * std::log(weight_) + settings_.rate * std::log(target));
    const double clamped = std::clamp(next, settings_.min, settings_.max);
    const bool changed = std::abs(clamped - weight_) > 1e-12 * weight_;
    weight_ = clamped;
    return changed;
  }

 private:
  Settings settings_;
  double weight_;
};

}  // namespace fmc
