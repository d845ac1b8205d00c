#include <cstdio>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "core/pose_manifold.hpp"
#include "core/trajectory_io.hpp"
#include "graph/solver/factor_graph.hpp"

namespace fmc {

int run_replay(int argc, const char* const* argv) {
  ArgParser args(
      "replay GRAPH",
      "Loads a saved factor graph (fuse --save-graph), solves it with the solver settings\n"
      "and plugins of --config, and writes the solved pose states as TUM. The same graph\n"
      "and settings give the same numbers, bit for bit: edit records or group weights in\n"
      "the file to try a change without rerunning the pipeline.");
  args.positional("GRAPH", "graph file written by fuse --save-graph");
  args.option("config", "PIPELINE", "pipeline YAML for fusion.solver and plugins");
  args.option("out", "FILE", "solved poses, TUM", std::nullopt, true);
  if (!args.parse(argc, argv)) return 0;
  auto registries = make_registries();
  SolverSettings settings;
  if (const auto path = args.find("config")) {
    const ConfigNode config = ConfigNode::load_file(*path);
    registries->load_plugins(config);
    if (const auto fusion = config.find("fusion")) {
      if (const auto solver = fusion->find("solver")) settings = read_solver_settings(*solver);
    }
  }
  FactorGraph graph = FactorGraph::load(args.get("GRAPH"), *registries);
  const SolveReport report = graph.solve(*registries, settings);
  std::printf("%s\n", report.message.c_str());
  for (const auto& g : report.groups) {
    std::printf("  group %-16s %6d blocks  weighted cost %.6g  chi2 %.6g\n", g.group.c_str(),
                g.residual_blocks, g.weighted_cost, g.chi_square);
  }
  Trajectory poses;
  for (const auto& [key, state] : graph.states()) {
    if (state.kind == StateKind::kPose)
      poses.push_back({state.stamp, pose_from_parameters(state.values.data())});
  }
  write_tum(args.get("out"), poses);
  std::printf("wrote %zu poses to %s\n", poses.size(), args.get("out").c_str());
  return report.usable ? 0 : 1;
}

}  // namespace fmc
