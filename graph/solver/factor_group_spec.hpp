// One factor group as a graph's YAML lists it (`fusion.factors`,
// `svio.window.factors`): the registered type, the group name its loss and
// weight apply to, the measurement source, the loss, the weight policy and
// the residual sigmas. Every graph reads its entries with this one parser and
// adds only its own checks (which state kinds it holds, which sources).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "factors/registries.hpp"

namespace fmc {

struct FactorGroupSpec {
  std::string group;   // `name:`, default the type
  std::string type;    // registered factor type
  std::string source;  // `source:`, empty when not given
  std::shared_ptr<const FactorType> factor;
  std::unique_ptr<WeightPolicy> policy;  // null when `weight:` is not given
  std::string loss_yaml = "{type: trivial}";
  bool loss_given = false;
  // One per residual entry: `sigma:` as a number or a list (1 when not given).
  std::vector<double> sigma;
};

// Reads `entry` against the type's registered keys and `graph_keys` (keys
// only this graph takes, e.g. the window's `camera`). The loss and the weight
// policy are built now, so a bad one fails at load, naming its line.
FactorGroupSpec read_factor_group(const ConfigNode& entry, const Registries& registries,
                                  const std::vector<std::string>& graph_keys = {});

// The registered type a one-type key names (`atm.corner_factor`,
// `atm.photometric.factor`); fails naming the line when it is unknown or
// `fits` refuses it: "factor type 'T' cannot be <role>: <requirement>".
std::shared_ptr<const FactorType> registered_factor_type(const Registries& registries,
                                                         const ConfigNode& node,
                                                         bool (*fits)(const FactorType&),
                                                         const std::string& role,
                                                         const std::string& requirement);

// Row-major diagonal square-root information 1 / sigma_i.
std::vector<double> diagonal_sqrt_information(const std::vector<double>& sigma);

}  // namespace fmc
