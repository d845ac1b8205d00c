// An example run-time plugin: a barometer/altimeter factor, one of the paper's
// future-work measurement sources. It ties one world pose at a stamp:
//   r = (p_z - z_measured) / sigma
// Build it as a shared library and list it under `plugins:` in a pipeline; a
// fusion factor entry {type: altitude, source: baro} then uses it.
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

}  // namespace

extern "C" int fmc_plugin_abi_version() { return fmc::kPluginAbiVersion; }

extern "C" void fmc_register_plugin(fmc::Registries& registries) {
  registries.factors.add({"altitude", "plugin: barometric altitude z of one world pose (1-dof)",
                          fmc::common_factor_keys(), std::make_shared<AltitudeFactor>()});
}
