// Benchmark: fusion time of a 10-minute flight at 30 Hz odometry (18 000
// nodes) with 40 tag fixes, the paper's weights, one core. Prints figures;
// it asserts nothing (targets live in the issue notes, not in tests).
//
//   build/bin/fusion_benchmark [PIPELINE.yaml]   (default: configs/pipelines/fmc_fusion.yaml)
#include <sys/resource.h>

#include <chrono>
#include <cstdio>

#include "core/config.hpp"
#include "eval/trajectory_metrics.hpp"
#include "experiments/benchmark_arguments.hpp"
#include "graph/fusion/stream_fusion.hpp"
#include "sim/drift_flight.hpp"

int main(int argc, char** argv) {
  using namespace fmc;
  if (bench::help_requested(argc, argv,
                            "usage: fusion_benchmark [PIPELINE.yaml]\n"
                            "Fusion time of a 10-minute flight at 30 Hz odometry with 40 tag\n"
                            "fixes on one core (default: configs/pipelines/fmc_fusion.yaml).\n"))
    return 0;
  try {
    const std::string pipeline =
        argc > 1 ? argv[1] : std::string(FMC_SOURCE_DIR) + "/configs/pipelines/fmc_fusion.yaml";
    DriftFlightConfig flight;
    flight.pattern.pattern = "zigzag";
    flight.pattern.longitudinal_m = 400.0;
    flight.pattern.leg_m = 8.0;
    flight.pattern.lateral_m = 8.0;
    flight.speed_mps = 1.0;
    flight.hover_s = 2.0;
    // Ten bundles along 400 m; 40 of their fixes, spread evenly over the flight.
    for (int i = 0; i < 10; ++i) flight.bundle_positions.emplace_back(-3.0 + 40.0 * i, 0.0, 4.0);
    flight.fix_rate_hz = 2.0;
    flight.max_fixes_per_pass = 10;
    flight.fix_range_m = 3.0;
    const DriftFlight data = simulate_drift_flight(flight);
    // Trim to exactly 10 minutes of odometry.
    LoggedStreams streams;
    for (const auto& s : data.odometry) {
      if (s.t < seconds_to_ns(600.0)) streams.odometry.push_back(s);
    }
    Trajectory candidates;
    for (const auto& s : data.fixes) {
      if (s.t < seconds_to_ns(600.0)) candidates.push_back(s);
    }
    const std::size_t wanted = std::min<std::size_t>(40, candidates.size());
    for (std::size_t i = 0; i < wanted; ++i)
      streams.fixes.push_back(candidates[i * candidates.size() / wanted]);
    auto registries = make_registries();
    const ConfigNode config = ConfigNode::load_file(pipeline);
    GlobalPoseGraph graph(config["fusion"], *registries);
    const auto start = std::chrono::steady_clock::now();
    fuse_streams(graph, streams);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const auto& stats = graph.stats();
    EvaluationOptions options;
    Trajectory truth(data.ground_truth.begin(),
                     data.ground_truth.begin() + static_cast<long>(streams.odometry.size()));
    const EvaluationResult fused = evaluate(truth, graph.trajectory(), options);
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    std::printf("fusion benchmark (%s)\n", pipeline.c_str());
    std::printf("  odometry nodes      %d (%.0f s at 30 Hz)\n", stats.odometry_nodes,
                ns_to_seconds(streams.odometry.back().t));
    std::printf("  fixes attached      %d (interpolated nodes %d)\n", stats.measurements_attached,
                stats.interpolated_nodes);
    std::printf("  solves              %d (%.1f iterations each, %d not converged)\n", stats.solves,
                static_cast<double>(stats.iterations) / std::max(1, stats.solves),
                stats.unconverged_solves);
    std::printf("  total fusion time   %.3f s (solver %.3f s, %.1f ms per solve)\n", seconds,
                stats.solve_time_s, 1e3 * stats.solve_time_s / std::max(1, stats.solves));
    std::printf("  fused APE RMSE      %.3f m over %.0f m\n", fused.ape.rmse, fused.path_length_m);
    std::printf("  peak resident       %.1f MiB\n", usage.ru_maxrss / 1024.0);
    std::printf("  target              < 2 s on one core: %s\n", seconds < 2.0 ? "met" : "NOT met");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fusion_benchmark: error: %s\n", e.what());
    return 1;
  }
}
