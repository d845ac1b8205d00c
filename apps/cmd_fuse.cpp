#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "apps/run_input.hpp"
#include "core/output_file.hpp"
#include "core/trajectory_io.hpp"
#include "eval/trajectory_metrics.hpp"
#include "graph/fmc_svil_pipeline.hpp"
#include "graph/fusion/stream_fusion.hpp"

namespace fmc {
namespace {

std::optional<CovarianceTable> sidecar(const ArgParser& args, const std::string& option,
                                       const std::string& stream, bool auto_detect,
                                       std::string* file) {
  if (const auto path = args.find(option)) {
    *file = *path;
    return read_covariance_sidecar(*path);
  }
  if (!auto_detect) return std::nullopt;
  // Beside the stream: svio.cov for svio.tum (as run and svio write them), or svio.tum.cov.
  for (const std::string& candidate :
       {std::filesystem::path(stream).replace_extension(".cov").string(), stream + ".cov"}) {
    if (!file_exists(candidate)) continue;
    CovarianceTable table = read_covariance_sidecar(candidate);
    // run writes atm.cov empty where its estimator gives no covariances.
    if (table.empty()) continue;
    if (!args.flag_set("quiet"))
      std::fprintf(stderr, "fuse: covariances of %s from %s\n", stream.c_str(), candidate.c_str());
    *file = candidate;
    return table;
  }
  return std::nullopt;
}

void print_progress(std::size_t index, std::size_t count, const GlobalPoseGraph& graph,
                    bool terminal) {
  const std::size_t step = std::max<std::size_t>(1, count / 10);
  if (terminal) {
    if (index % std::max<std::size_t>(1, count / 200) != 0 && index + 1 != count) return;
    const int width = 30;
    const int filled = static_cast<int>(width * (index + 1) / count);
    std::fprintf(stderr, "\r[%s%s] %3zu%%  fixes %d  solves %d", std::string(filled, '#').c_str(),
                 std::string(width - filled, '.').c_str(), 100 * (index + 1) / count,
                 graph.stats().measurements_attached, graph.stats().solves);
    if (index + 1 == count) std::fprintf(stderr, "\n");
  } else if ((index + 1) % step == 0 || index + 1 == count) {
    std::fprintf(stderr, "fuse: %zu/%zu poses, %d fixes attached, %d solves\n", index + 1, count,
                 graph.stats().measurements_attached, graph.stats().solves);
  }
}

}  // namespace

int run_fuse(int argc, const char* const* argv) {
  ArgParser args(
      "fuse CONFIG",
      "Reprocesses logged odometry (local IR frame) and tag fixes (world frame) through\n"
      "the weighted global pose graph of the pipeline's `fusion:` section, in timestamp\n"
      "order as online. Writes DIR/trajectory.tum (the smoothed solution), DIR/online.tum\n"
      "(each pose as output at its time), DIR/T_world_IR.txt and, with --gt,\n"
      "DIR/metrics.json. Covariances come from sidecars beside the inputs when present (svio.cov\n"
      "beside svio.tum, as run writes them, or svio.tum.cov), or --odom-cov/--fixes-cov.");
  args.positional("CONFIG", "pipeline YAML (its fusion: and plugins: sections are used)");
  args.option("odom", "FILE", "odometry trajectory, TUM or EuRoC CSV", std::nullopt, true);
  args.option("fixes", "FILE", "tag fixes (source 'atm'), TUM or EuRoC CSV", std::nullopt, true);
  args.option("out", "DIR", "output directory (created)", std::nullopt, true);
  args.option("gt", "FILE", "ground truth, world frame, to evaluate against");
  args.option("odom-cov", "FILE", "odometry covariance sidecar");
  args.option("fixes-cov", "FILE", "fix covariance sidecar");
  args.option("t-max-diff", "S", "evaluation association gap, seconds", "0.01");
  args.flag("no-sidecars", "ignore the .cov sidecars found beside the inputs");
  args.flag("save-graph",
            "write DIR/graph.txt, the factor graph as the last solve saw it (fmc-svil replay)");
  add_pipeline_override_argument(args);
  args.flag("verbose", "echo every config value read");
  args.flag("quiet", "no progress output");
  if (!args.parse(argc, argv)) return 0;
  set_config_echo(args.flag_set("verbose"));

  const ConfigNode config = ConfigNode::load_file(args.get("CONFIG"), pipeline_overrides(args));
  config.expect_keys(pipeline_sections());
  auto registries = make_registries();
  registries->load_plugins(config);
  GlobalPoseGraph graph(config["fusion"], *registries);

  LoggedStreams streams;
  const bool auto_detect = !args.flag_set("no-sidecars");
  streams.odometry = read_trajectory(args.get("odom"));
  streams.fixes = read_trajectory(args.get("fixes"));
  streams.odometry_covariance =
      sidecar(args, "odom-cov", args.get("odom"), auto_detect, &streams.odometry_covariance_file);
  streams.fix_covariance =
      sidecar(args, "fixes-cov", args.get("fixes"), auto_detect, &streams.fix_covariance_file);
  std::optional<Trajectory> ground_truth;
  if (const auto gt = args.find("gt")) ground_truth = read_trajectory(*gt);
  if (streams.odometry.empty()) throw InputError(args.get("odom") + ": no poses");
  if (!graph.consumes(streams.fixes_source)) {
    std::fprintf(
        stderr, "fuse: warning: no factor in fusion.factors takes source '%s'; fixes are ignored\n",
        streams.fixes_source.c_str());
  }

  const std::string out = args.get("out");
  std::filesystem::create_directories(out);
  if (args.flag_set("save-graph")) graph.set_graph_snapshot_path(out + "/graph.txt");
  TumWriter online(out + "/online.tum");
  const bool quiet = args.flag_set("quiet");
  const bool terminal = isatty(fileno(stderr)) != 0;
  try {
    fuse_streams(graph, streams,
                 [&](std::size_t index, std::size_t count, const StampedPose& pose) {
                   online.write(pose.t, pose.pose);
                   if (!quiet) print_progress(index, count, graph, terminal);
                 });
  } catch (...) {
    // Keep what was estimated so far: a valid trajectory of every pose up to the fault.
    write_tum(out + "/trajectory.tum", graph.trajectory());
    throw;
  }
  const Trajectory trajectory = graph.trajectory();
  write_tum(out + "/trajectory.tum", trajectory);
  write_T_world_IR(out + "/T_world_IR.txt", graph.T_world_IR());

  const FusionStats& s = graph.stats();
  if (s.odometry_duplicates > 0) {
    std::fprintf(stderr,
                 "fuse: warning: skipped %d odometry poses that repeat the previous stamp\n",
                 s.odometry_duplicates);
  }
  std::printf(
      "fused %d odometry poses and %d fixes (%d late, %d unassociated, %d unused, %d gated, %d of "
      "them by tilt) in %d solves, %.3f s solving\n",
      s.odometry_nodes, s.measurements_attached, s.measurements_late, s.measurements_unassociated,
      s.measurements_unused, s.measurements_gated, s.measurements_tilt_gated, s.solves,
      s.solve_time_s);
  std::printf("last solve: %s\n", s.last_solve.message.c_str());
  std::printf("wrote %s/trajectory.tum, %s/online.tum, %s/T_world_IR.txt\n", out.c_str(),
              out.c_str(), out.c_str());

  if (ground_truth) {
    EvaluationOptions options;
    options.t_max_diff_s = args.get_double("t-max-diff");
    const EvaluationResult fused = evaluate(*ground_truth, trajectory, options);
    const EvaluationResult online_result =
        evaluate(*ground_truth, graph.online_trajectory(), options);
    EvaluationOptions origin = options;
    origin.alignment = Alignment::kOrigin;
    const EvaluationResult odometry = evaluate(*ground_truth, streams.odometry, origin);
    std::string fused_json = to_json(fused, options);
    fused_json.pop_back();  // extend the eval object with the online and odometry figures
    write_output_file(out + "/metrics.json",
                      fused_json + ", \"online\": " + to_json(online_result, options) +
                          ", \"odometry\": " + to_json(odometry, origin) + "}\n");
    std::printf(
        "\nAPE against %s (world frame; odometry aligned at its first pose):\n%s\n%s\n%s\n%s\n",
        args.get("gt").c_str(), statistics_header().c_str(),
        format_statistics_row("odometry", odometry.ape).c_str(),
        format_statistics_row("fused (online)", online_result.ape).c_str(),
        format_statistics_row("fused (smoothed)", fused.ape).c_str());
    std::printf("wrote %s/metrics.json\n", out.c_str());
  }
  return 0;
}

}  // namespace fmc
