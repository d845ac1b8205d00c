#include <cstdio>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "factors/registries.hpp"

namespace fmc {
namespace {

template <typename R>
void print_registry(const R& registry, const char* title) {
  std::printf("%s:\n", title);
  for (const auto& [name, entry] : registry.entries()) {
    std::printf("  %-20s %s\n", name.c_str(), entry.description.c_str());
    if (entry.keys.empty()) continue;
    std::string keys;
    for (const auto& k : entry.keys) keys += (keys.empty() ? "" : ", ") + k.key;
    std::printf("  %-20s keys: %s\n", "", keys.c_str());
  }
  std::printf("\n");
}

}  // namespace

int run_factors(int argc, const char* const* argv) {
  ArgParser args("factors",
                 "Lists every registered factor type, loss function and weight policy with a\n"
                 "one-line description and its config keys, after loading the plugins named in\n"
                 "--config (its `plugins:` list) and --plugin.");
  args.option("config", "PIPELINE", "pipeline YAML whose plugins to load");
  args.option("plugin", "LIB", "a plugin shared library to load");
  args.flag("verbose", "echo each key's documentation");
  if (!args.parse(argc, argv)) return 0;
  auto registries = make_registries();
  if (const auto config = args.find("config"))
    registries->load_plugins(ConfigNode::load_file(*config));
  if (const auto plugin = args.find("plugin")) registries->load_plugin(*plugin);

  print_registry(registries->factors, "factor types");
  print_registry(registries->losses, "loss functions (loss: {type: NAME, ...})");
  print_registry(registries->weight_policies, "weight policies (weight: {policy: NAME, ...})");
  if (args.flag_set("verbose")) {
    std::printf("factor keys:\n");
    for (const auto& k : common_factor_keys())
      std::printf("  %-10s %s\n", k.key.c_str(), k.description.c_str());
  }
  for (const auto& p : registries->plugins()) std::printf("plugin loaded: %s\n", p.path().c_str());
  return 0;
}

}  // namespace fmc
