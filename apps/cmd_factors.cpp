#include <cstdio>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "factors/registries.hpp"
#include "graph/fusion/global_pose_graph.hpp"
#include "graph/svio/sliding_window_estimator.hpp"
#include "graph/tags/joint_tag_estimator.hpp"
#include "graph/tags/photometric_tag_refiner.hpp"

namespace fmc {
namespace {

// Each entry's name, description and keys, and what `extra` says of it.
template <typename R, typename Extra>
void print_registry(const R& registry, const char* title, const Extra& extra) {
  std::printf("%s:\n", title);
  for (const auto& [name, entry] : registry.entries()) {
    std::printf("  %-20s %s\n", name.c_str(), entry.description.c_str());
    std::string keys;
    for (const auto& k : entry.keys) keys += (keys.empty() ? "" : ", ") + k.key;
    if (!keys.empty()) std::printf("  %-20s keys: %s\n", "", keys.c_str());
    const std::string more = extra(entry);
    if (!more.empty()) std::printf("  %-20s %s\n", "", more.c_str());
  }
  std::printf("\n");
}

constexpr auto kNothingMore = [](const auto&) { return std::string(); };

// Which graphs can take a factor type, from its states: the rules the window
// and the global pose graph apply when they read their `factors:` lists.
std::string graphs_taking(const FactorType& type) {
  std::string window;
  switch (window_factor_role(type)) {
    case WindowFactorRole::kImu:
      window = "svio.window.factors (IMU between keyframes)";
      break;
    case WindowFactorRole::kReprojection:
      window = "svio.window.factors (reprojection, camera: left or right)";
      break;
    case WindowFactorRole::kStereoDepth:
      window = "svio.window.factors (stereo depth at the anchor)";
      break;
    case WindowFactorRole::kKeyframeMeasurement:
      window = "svio.window.factors (on a keyframe, with source:)";
      break;
    case WindowFactorRole::kPrior:
      window = "svio.window.factors (the marginalisation prior)";
      break;
    case WindowFactorRole::kNone:
      break;
  }
  std::string fusion;
  switch (fusion_factor_role(type)) {
    case FusionFactorRole::kOdometry:
      fusion = "fusion.factors (between consecutive poses)";
      break;
    case FusionFactorRole::kPoseMeasurement:
      fusion = "fusion.factors (on one pose, with source:)";
      break;
    case FusionFactorRole::kNone:
      break;
  }
  std::vector<std::string> graphs;
  for (const std::string& g : {window, fusion})
    if (!g.empty()) graphs.push_back(g);
  if (fits_corner_factor(type)) graphs.push_back("atm.corner_factor (the joint tag solve)");
  if (fits_photometric_factor(type))
    graphs.push_back("atm.photometric.factor (the photometric refinement)");
  if (graphs.empty()) return "none of the YAML-built graphs (states it ties)";
  std::string out;
  for (const std::string& g : graphs) out += (out.empty() ? "" : "; ") + g;
  return out;
}

}  // namespace

int run_factors(int argc, const char* const* argv) {
  ArgParser args(
      "factors",
      "Lists every registered factor type, state kind, loss function and weight policy\n"
      "with a one-line description and its config keys, after loading the plugins named in\n"
      "--config (its `plugins:` list) and --plugin.");
  args.option("config", "PIPELINE", "pipeline YAML whose plugins to load");
  args.option("plugin", "LIB", "a plugin shared library to load");
  args.flag("verbose", "echo each key's documentation");
  if (!args.parse(argc, argv)) return 0;
  auto registries = make_registries();
  if (const auto config = args.find("config"))
    registries->load_plugins(ConfigNode::load_file(*config));
  if (const auto plugin = args.find("plugin")) registries->load_plugin(*plugin);

  print_registry(registries->factors, "factor types", [](const auto& entry) {
    std::string ties;
    for (const StateKind& k : entry.value->state_kinds())
      ties += (ties.empty() ? "" : ", ") + std::string(k.name);
    if (entry.value->variable_arity()) ties = "the states each record lists";
    return "ties: " + ties + "; in: " + graphs_taking(*entry.value);
  });
  print_registry(
      registries->state_kinds, "state kinds (what factor types tie)", [](const auto& entry) {
        const StateKind& k = entry.value;
        return "block of " + std::to_string(k.parameter_size) + ", tangent " +
               std::to_string(k.tangent_size) + (k.manifold ? ", on a manifold" : ", Euclidean");
      });
  print_registry(registries->losses, "loss functions (loss: {type: NAME, ...})", kNothingMore);
  print_registry(registries->weight_policies, "weight policies (weight: {policy: NAME, ...})",
                 kNothingMore);
  if (args.flag_set("verbose")) {
    std::printf("factor keys:\n");
    for (const auto& k : common_factor_keys())
      std::printf("  %-10s %s\n", k.key.c_str(), k.description.c_str());
  }
  for (const auto& p : registries->plugins()) std::printf("plugin loaded: %s\n", p.path().c_str());
  return 0;
}

}  // namespace fmc
