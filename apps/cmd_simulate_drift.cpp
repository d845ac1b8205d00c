#include <cstdio>
#include <filesystem>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "sim/drift_flight.hpp"

namespace fmc {

int run_simulate_drift(int argc, const char* const* argv) {
  ArgParser args(
      "simulate-drift CONFIG",
      "Simulates a flight under the bridge without images: ground truth (world frame), an\n"
      "odometry that drifts like a VIO (IR frame) and tag fixes near the pier bundles, each\n"
      "with a covariance sidecar. Writes DIR/gt.tum, DIR/odom.tum, DIR/atm.tum (+ .cov).");
  args.positional("CONFIG", "flight YAML (see configs/sim/)");
  args.option("out", "DIR", "output directory (created)", std::nullopt, true);
  args.option("seed", "N", "override the config's seed");
  args.flag("verbose", "echo every config value read");
  if (!args.parse(argc, argv)) return 0;
  set_config_echo(args.flag_set("verbose"));
  DriftFlightConfig config = read_drift_flight_config(ConfigNode::load_file(args.get("CONFIG")));
  if (args.find("seed")) config.seed = static_cast<unsigned long long>(args.get_int("seed"));
  const DriftFlight flight = simulate_drift_flight(config);
  std::filesystem::create_directories(args.get("out"));
  write_drift_flight(flight, args.get("out"));
  double length = 0.0;
  for (std::size_t k = 1; k < flight.ground_truth.size(); ++k) {
    length += (flight.ground_truth[k].pose.p - flight.ground_truth[k - 1].pose.p).norm();
  }
  std::printf("simulated %.1f s, %.1f m path, %zu odometry poses, %zu fixes (seed %llu) into %s\n",
              ns_to_seconds(flight.ground_truth.back().t), length, flight.odometry.size(),
              flight.fixes.size(), config.seed, args.get("out").c_str());
  return 0;
}

}  // namespace fmc
