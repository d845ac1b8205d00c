// fmc-svil: fiducial-marker-corrected stereo visual-inertial localisation.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"

namespace {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(int, const char* const*);
};

constexpr Command kCommands[] = {
    {"run", "FMC-SVIL end to end on a recorded (EuRoC, ROS1 or ROS 2 bag) or simulated flight",
     fmc::run_run},
    {"fuse", "fuse logged odometry and tag fixes in the weighted global pose graph (Eq. 23-25)",
     fmc::run_fuse},
    {"eval", "APE/RPE of an estimated trajectory against a reference, evo-compatible",
     fmc::run_eval},
    {"replay", "solve a saved factor graph again (exact replay of a fuse solve)", fmc::run_replay},
    {"factors", "list registered factor types, loss functions and weight policies",
     fmc::run_factors},
    {"simulate", "simulate a bridge flight: rendered stereo images, IMU, ground truth (EuRoC/ASL)",
     fmc::run_simulate},
    {"simulate-drift", "simulate a bridge flight's ground truth, drifting odometry and tag fixes",
     fmc::run_simulate_drift},
    {"svio", "SVIO alone on a simulated flight or an EuRoC folder: trajectory, drift, timing",
     fmc::run_svio},
    {"sweep", "many runs over a grid of config values, locally in parallel or on Slurm",
     fmc::run_sweep},
    {"lab", "the laboratory experiment of Sec. 4.1: ATM Cases 1-4 against distance and angle",
     fmc::run_lab},
    {"bag", "a ROS1 or ROS 2 bag: info, export to EuRoC/ASL, convert between ROS1, MCAP, sqlite3",
     fmc::run_bag},
    {"check-config", "load a config (pipeline, camchain, imu, tag map, flight) and report it",
     fmc::run_check_config},
};

void print_usage() {
  std::printf(
      "usage: fmc-svil <command> [arguments] [--help]\n\n"
      "Fiducial-marker-corrected stereo visual-inertial localisation under bridge girders.\n\n"
      "commands:\n");
  for (const auto& c : kCommands) std::printf("  %-16s %s\n", c.name, c.summary);
  std::printf("\nRun 'fmc-svil <command> --help' for a command's options.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0 ||
      std::strcmp(argv[1], "help") == 0) {
    print_usage();
    return argc < 2 ? 2 : 0;
  }
  if (std::strcmp(argv[1], "--version") == 0) {
    std::printf("fmc-svil 0.1.0\n");
    return 0;
  }
  for (const auto& c : kCommands) {
    if (std::strcmp(argv[1], c.name) != 0) continue;
    try {
      return c.run(argc - 2, argv + 2);
    } catch (const fmc::UsageError& e) {
      std::fprintf(stderr, "fmc-svil %s: error: %s (see 'fmc-svil %s --help')\n", c.name, e.what(),
                   c.name);
      return 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fmc-svil %s: error: %s\n", c.name, e.what());
      return 1;
    }
  }
  std::fprintf(stderr, "fmc-svil: error: unknown command '%s' (run 'fmc-svil --help')\n", argv[1]);
  return 2;
}
