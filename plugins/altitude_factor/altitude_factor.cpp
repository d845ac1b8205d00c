// An example run-time plugin: a barometer/altimeter factor, one of the paper's
// future-work measurement sources. `altitude` ties one pose at a stamp:
//   r = (p_z - z_measured) / sigma
// `baro_altitude` ties a pose and a state kind this plugin adds,
// `altitude_offset` (the barometer's zero against the graph's, 1 value,
// Euclidean), which the graph estimates with the poses:
//   r = (p_z + offset - z_measured) / sigma
// Build it as a shared library and list it under `plugins:` in a pipeline; a
// fusion or window factor entry {type: altitude, source: baro} then uses it.
#include <ceres/autodiff_cost_function.h>

#include "factors/plugin_api.hpp"

namespace {

struct AltitudeResidual {
  AltitudeResidual(double z, double whitening) : z_(z), whitening_(whitening) {}
  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    residual[0] = T(whitening_) * (pose[2] - T(z_));
    return true;
  }
  double z_;
  double whitening_;
};

struct OffsetAltitudeResidual {
  OffsetAltitudeResidual(double z, double whitening) : z_(z), whitening_(whitening) {}
  template <typename T>
  bool operator()(const T* const pose, const T* const offset, T* residual) const {
    residual[0] = T(whitening_) * (pose[2] + offset[0] - T(z_));
    return true;
  }
  double z_;
  double whitening_;
};

// Constant-initialised; its name stays valid while the library is loaded
// (for the process: plugins load RTLD_NODELETE).
const fmc::StateKind kAltitudeOffset{"altitude_offset", 1, 1, nullptr};

class AltitudeFactor final : public fmc::FactorType {
 public:
  std::vector<fmc::StateKind> state_kinds() const override { return {fmc::StateKind::kPose}; }
  int measurement_size() const override { return 1; }
  int residual_size() const override { return 1; }
  std::unique_ptr<ceres::CostFunction> create_cost(const fmc::FactorRecord& record) const override {
    fmc::validate_record(*this, record);
    const double whitening = std::sqrt(record.weight) * record.sqrt_information[0];
    return std::make_unique<ceres::AutoDiffCostFunction<AltitudeResidual, 1, 7>>(
        new AltitudeResidual(record.measurement[0], whitening));
  }
};

class OffsetAltitudeFactor final : public fmc::FactorType {
 public:
  std::vector<fmc::StateKind> state_kinds() const override {
    return {fmc::StateKind::kPose, kAltitudeOffset};
  }
  int measurement_size() const override { return 1; }
  int residual_size() const override { return 1; }
  std::unique_ptr<ceres::CostFunction> create_cost(const fmc::FactorRecord& record) const override {
    fmc::validate_record(*this, record);
    const double whitening = std::sqrt(record.weight) * record.sqrt_information[0];
    return std::make_unique<ceres::AutoDiffCostFunction<OffsetAltitudeResidual, 1, 7, 1>>(
        new OffsetAltitudeResidual(record.measurement[0], whitening));
  }
};

}  // namespace

extern "C" int fmc_plugin_abi_version() { return fmc::kPluginAbiVersion; }

extern "C" void fmc_register_plugin(fmc::Registries& registries) {
  registries.factors.add({"altitude", "plugin: barometric altitude z of one world pose (1-dof)",
                          fmc::common_factor_keys(), std::make_shared<AltitudeFactor>()});
  registries.state_kinds.add({kAltitudeOffset.name,
                              "plugin: a barometer's zero against the graph's height (m)",
                              {},
                              kAltitudeOffset});
  registries.factors.add({"baro_altitude",
                          "plugin: barometric altitude z of one pose, read against the "
                          "barometer's estimated zero (an altitude_offset state)",
                          fmc::common_factor_keys(), std::make_shared<OffsetAltitudeFactor>()});
}
