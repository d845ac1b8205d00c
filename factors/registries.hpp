// The registries of factor types, loss functions and weight policies, filled
// explicitly by register_builtins() and by run-time plugins (dlopen).
#pragma once

#include <ceres/loss_function.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/registry.hpp"
#include "factors/factor_type.hpp"
#include "factors/weight_policy.hpp"

namespace fmc {

using FactorRegistry = Registry<std::shared_ptr<const FactorType>>;
using StateKindRegistry = Registry<StateKind>;
using LossFactory = std::function<std::unique_ptr<ceres::LossFunction>(const ConfigNode&)>;
using LossRegistry = Registry<LossFactory>;
using WeightPolicyFactory = std::function<std::unique_ptr<WeightPolicy>(const ConfigNode&)>;
using WeightPolicyRegistry = Registry<WeightPolicyFactory>;

// A dlopen'ed plugin library; closed on destruction (loaded RTLD_NODELETE, so
// code it registered stays valid for the life of the process).
class PluginLibrary {
 public:
  explicit PluginLibrary(const std::string& path);
  ~PluginLibrary();
  PluginLibrary(const PluginLibrary&) = delete;
  PluginLibrary& operator=(const PluginLibrary&) = delete;
  PluginLibrary(PluginLibrary&& other) noexcept;
  PluginLibrary& operator=(PluginLibrary&&) = delete;
  void* symbol(const char* name) const;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  void* handle_ = nullptr;
};

class Registries {
 public:
  Registries();  // empty; see make_registries()

  FactorRegistry factors{"factor type"};
  StateKindRegistry state_kinds{"state kind"};
  LossRegistry losses{"loss function"};
  WeightPolicyRegistry weight_policies{"weight policy"};

  // Loads a plugin library and calls its entry point fmc_register_plugin.
  void load_plugin(const std::string& path);
  // Loads every library named in a config's `plugins:` list (paths relative to
  // the config file's directory).
  void load_plugins(const ConfigNode& root);
  const std::vector<PluginLibrary>& plugins() const { return plugins_; }

  // A loss from {type: huber, scale: 1.0}.
  std::unique_ptr<ceres::LossFunction> create_loss(const ConfigNode& node) const;
  // A weight policy from {policy: fixed, value: 0.1}.
  std::unique_ptr<WeightPolicy> create_weight_policy(const ConfigNode& node) const;

 private:
  std::vector<PluginLibrary> plugins_;
};

// Registers every built-in factor, loss and weight policy (the single place;
// no static initialisers).
void register_builtins(Registries& registries);

// Registries with the built-ins.
std::unique_ptr<Registries> make_registries();

// The keys every factor entry of a graph config accepts.
std::vector<ConfigKeyDoc> common_factor_keys();

}  // namespace fmc
