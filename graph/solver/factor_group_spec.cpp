#include "graph/solver/factor_group_spec.hpp"

#include <yaml-cpp/yaml.h>

namespace fmc {

FactorGroupSpec read_factor_group(const ConfigNode& entry, const Registries& registries,
                                  const std::vector<std::string>& graph_keys) {
  entry.expect_map();
  const ConfigNode type_node = entry["type"];
  const auto& registered = registries.factors.at(type_node.as<std::string>(), &type_node);
  std::vector<std::string> allowed = {"type"};
  for (const auto& k : registered.keys) allowed.push_back(k.key);
  allowed.insert(allowed.end(), graph_keys.begin(), graph_keys.end());
  entry.expect_keys(allowed);

  FactorGroupSpec spec;
  spec.type = registered.name;
  spec.factor = registered.value;
  spec.group = entry.get_or<std::string>("name", spec.type);
  if (spec.group.empty() || spec.group.find_first_of(" \t\n") != std::string::npos)
    entry["name"].fail("group names must be non-empty and cannot contain spaces");
  if (const auto source = entry.find("source")) {
    spec.source = source->as<std::string>();
    if (spec.source.empty()) source->fail("must name a measurement source");
  }
  if (const auto loss = entry.find("loss")) {
    loss->expect_map();
    registries.create_loss(*loss);  // validates now, not at the first solve
    YAML::Emitter out;
    out << YAML::Flow << loss->yaml();
    spec.loss_yaml = out.c_str();
    spec.loss_given = true;
  }
  if (const auto weight = entry.find("weight"))
    spec.policy = registries.create_weight_policy(*weight);
  const int n = spec.factor->residual_size();
  if (n == FactorType::kVariableSize) {
    if (entry.find("sigma"))
      entry["sigma"].fail("'" + spec.type + "' sets its residual's size and noise per record");
    return spec;
  }
  spec.sigma.assign(static_cast<std::size_t>(n), 1.0);
  if (const auto sigma = entry.find("sigma")) {
    if (sigma->is_scalar()) {
      spec.sigma.assign(static_cast<std::size_t>(n), sigma->as<double>());
    } else {
      spec.sigma = sigma->as_numbers(n);
    }
    for (const double s : spec.sigma) {
      if (!(s > 0.0 && std::isfinite(s))) sigma->fail("sigmas must be positive and finite");
    }
  }
  return spec;
}

std::shared_ptr<const FactorType> registered_factor_type(const Registries& registries,
                                                         const ConfigNode& node,
                                                         bool (*fits)(const FactorType&),
                                                         const std::string& role,
                                                         const std::string& requirement) {
  const std::string name = node.as<std::string>();
  const std::shared_ptr<const FactorType> type = registries.factors.at(name, &node).value;
  if (!fits(*type)) node.fail("factor type '" + name + "' cannot be " + role + ": " + requirement);
  return type;
}

std::vector<double> diagonal_sqrt_information(const std::vector<double>& sigma) {
  const std::size_t n = sigma.size();
  std::vector<double> out(n * n, 0.0);
  for (std::size_t i = 0; i < n; ++i) out[i * n + i] = 1.0 / sigma[i];
  return out;
}

}  // namespace fmc
