#include <cstdio>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "apps/progress.hpp"
#include "core/error.hpp"
#include "sim/flight_simulation.hpp"

namespace fmc {

int run_simulate(int argc, const char* const* argv) {
  ArgParser args(
      "simulate CONFIG",
      "Simulates a flight under the bridge: rendered stereo images (D455, Table 3), 200 Hz IMU\n"
      "and ground truth, written as an EuRoC/ASL folder (DIR/mav0/cam0, cam1, imu0,\n"
      "state_groundtruth_estimate0) with DIR/camchain.yaml, DIR/imu.yaml and DIR/tag_map.yaml.");
  args.positional("CONFIG", "simulator YAML (see configs/sim/zigzag_sunny.yaml)");
  args.option("out", "DIR", "output directory (created)", std::nullopt, true);
  args.option("seed", "N", "override the config's seed");
  args.option("duration", "S", "simulate only the first S seconds");
  args.flag("no-images", "IMU, ground truth and calibration only");
  args.flag(
      "bag",
      "also write DIR/flight.bag (ROS1: /cam0/image_raw, /cam1/image_raw, /imu0, /groundtruth)");
  args.option("ros2", "STORAGE",
              "also write the ROS 2 bag DIR/flight_ros2/ (rosbag2 directory, mcap or sqlite3; "
              "the same topics)");
  args.flag("verbose", "echo every config value read");
  args.flag("quiet", "no progress output");
  if (!args.parse(argc, argv)) return 0;
  set_config_echo(args.flag_set("verbose"));
  const ConfigNode root = ConfigNode::load_file(args.get("CONFIG"));
  SimulationConfig config = read_simulation_config(root);
  if (root.has("faults") && !args.flag_set("quiet"))
    std::fprintf(stderr,
                 "fmc-svil simulate: note: %s: faults: apply where the flight is streamed "
                 "(fmc-svil run --data %s) or given by run --faults; the written flight is "
                 "clean\n",
                 args.get("CONFIG").c_str(), args.get("CONFIG").c_str());
  if (args.find("seed")) {
    config.seed = static_cast<unsigned long long>(args.get_int("seed"));
    config.world.seed = config.imu.seed = config.seed;
  }
  const double duration = args.find("duration") ? args.get_double("duration") : 0.0;
  SimulationBags bags;
  if (args.flag_set("bag")) bags.ros1_bag = args.get("out") + "/flight.bag";
  if (args.find("ros2")) {
    bags.ros2_storage = args.get("ros2");
    if (bags.ros2_storage == "db3") bags.ros2_storage = "sqlite3";
    if (bags.ros2_storage != "mcap" && bags.ros2_storage != "sqlite3")
      throw ConfigError("--ros2 " + args.get("ros2") + ": expected mcap or sqlite3 (db3)");
    bags.ros2_directory = args.get("out") + "/flight_ros2";
  }
  const ProgressLine progress("simulate", "frame", args.flag_set("quiet"));
  const SimulationSummary s = write_simulated_flight(
      config, args.get("out"), duration, !args.flag_set("no-images"),
      [&](std::size_t f, std::size_t n) {
        if (f % 5 == 0 || f + 1 == n) progress.update(f + 1, n);
      },
      bags);
  std::printf("simulated %.1f s (%.1f m path): %zu IMU samples, %zu stereo frames", s.duration_s,
              s.path_length_m, s.imu_samples, s.stereo_frames);
  if (s.stereo_frames > 0)
    std::printf(", %.1f stereo frames/s rendered", s.stereo_frames / s.render_seconds);
  std::printf("\nwrote %s (EuRoC/ASL), camchain.yaml, imu.yaml, tag_map.yaml%s%s\n",
              args.get("out").c_str(), bags.ros1_bag.empty() ? "" : ", flight.bag",
              bags.ros2_directory.empty()
                  ? ""
                  : (", flight_ros2/ (ROS 2, " + bags.ros2_storage + ")").c_str());
  return 0;
}

}  // namespace fmc
