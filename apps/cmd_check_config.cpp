#include <cstdio>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "core/calibration.hpp"
#include "core/error.hpp"
#include "core/euroc_calibration.hpp"
#include "core/tag_map.hpp"
#include "graph/fmc_svil_pipeline.hpp"
#include "graph/fusion/global_pose_graph.hpp"
#include "graph/svio/svio_odometry.hpp"
#include "graph/tags/atm_estimator.hpp"
#include "sim/drift_flight.hpp"
#include "sim/fault_injection.hpp"

namespace fmc {

int run_check_config(int argc, const char* const* argv) {
  ArgParser args("check-config FILE",
                 "Loads a config file as the given kind, reports what it holds, and fails with\n"
                 "a one-line error (file, line, key) when it is malformed. With --verbose every\n"
                 "value read is echoed.");
  args.positional("FILE", "the YAML file");
  args.option("kind", "KIND",
              "pipeline | camchain | imu | euroc (FILE: an EuRoC/ASL folder's mav0/*/sensor.yaml) "
              "| tag_map | "
              "flight | faults (a run --faults file)",
              "pipeline");
  args.flag("verbose", "echo every value read");
  if (!args.parse(argc, argv)) return 0;
  set_config_echo(args.flag_set("verbose"));
  const std::string kind = args.get("kind");
  const std::string file = args.get("FILE");
  const auto print_cameras = [](const CameraChain& chain) {
    for (const auto& cam : chain.cameras) {
      std::printf("%s: %dx%d pinhole fx %.3f fy %.3f cx %.3f cy %.3f, %s, |t_cam_imu| %.4f m\n",
                  cam.name.c_str(), cam.width, cam.height, cam.intrinsics[0], cam.intrinsics[1],
                  cam.intrinsics[2], cam.intrinsics[3], to_string(cam.distortion),
                  cam.T_cam_imu.p.norm());
    }
  };
  const auto print_imu = [](const ImuCalibration& imu) {
    std::printf(
        "imu: %.1f Hz, gyro %.3g rad/s/sqrt(Hz) rw %.3g, accel %.3g m/s^2/sqrt(Hz) rw %.3g\n",
        imu.update_rate_hz, imu.gyroscope_noise_density, imu.gyroscope_random_walk,
        imu.accelerometer_noise_density, imu.accelerometer_random_walk);
  };
  if (kind == "camchain") {
    print_cameras(read_camchain_file(file));
  } else if (kind == "imu") {
    print_imu(read_imu_calibration_file(file));
  } else if (kind == "euroc") {
    const std::optional<EurocCalibration> euroc = read_euroc_calibration(file);
    if (!euroc) throw InputError(file + ": no mav0/cam0/sensor.yaml (not an EuRoC/ASL folder)");
    print_cameras(euroc->cameras);
    print_imu(euroc->imu);
  } else if (kind == "faults") {
    const FaultPlan plan = read_fault_plan_file(file);
    std::printf("faults: %zu, seed %llu (a run's own seed when the file gives none)\n",
                plan.faults.size(), plan.seed);
    for (const Fault& f : plan.faults) std::printf("  %s\n", describe(f).c_str());
  } else if (kind == "tag_map") {
    const TagMap map = read_tag_map_file(file);
    for (const auto& b : map.bundles) {
      std::printf("%s: %zu tags at (%.3f, %.3f, %.3f)\n", b.name.c_str(), b.tags.size(),
                  b.T_world_bundle.p.x(), b.T_world_bundle.p.y(), b.T_world_bundle.p.z());
    }
  } else if (kind == "flight") {
    const DriftFlightConfig c = read_drift_flight_config(ConfigNode::load_file(file));
    std::printf("flight: %s, %.1f m longitudinal, %zu bundles, seed %llu\n",
                c.pattern.pattern.c_str(), c.pattern.longitudinal_m, c.bundle_positions.size(),
                c.seed);
  } else if (kind == "pipeline") {
    const ConfigNode config = ConfigNode::load_file(file);
    config.expect_keys(pipeline_sections());
    auto registries = make_registries();
    registries->load_plugins(config);
    // Everything is read before anything is printed: an error is the only line.
    // A fusion section alone is a pipeline for `fmc-svil fuse` and `replay`,
    // which read logged odometry and fixes; beside svio, run needs an atm too.
    const bool fusion_only = config.has("fusion") && !config.has("atm") && !config.has("svio");
    if (config.has("atm") != config.has("fusion") && !fusion_only) {
      (config.has("atm") ? config["atm"] : config["fusion"])
          .fail("atm and fusion go together (the fusion uses the ATM's fixes)");
    }
    char line[256];
    std::string report;
    if (config.has("fusion")) {
      const GlobalPoseGraph graph(config["fusion"], *registries);
      std::snprintf(line, sizeof(line), "pipeline: %sfusion horizon %.1f s, %zu factor groups\n",
                    fusion_only ? "fusion only (for fmc-svil fuse and replay), " : "",
                    graph.settings().horizon_s, graph.graph().groups().size());
      report = line;
    } else {
      report = "pipeline: SVIO alone (no atm, no fusion)\n";
    }
    if (const auto atm = config.find("atm")) {
      const AtmSettings s = read_atm_settings(*atm);
      std::snprintf(line, sizeof(line), "atm: estimator %s, stereo gate %.3f m, decimate %.1f\n",
                    to_string(s.estimator), s.stereo_gate_m, s.detector.decimate);
      report += line;
    }
    if (const auto svio = config.find("svio")) {
      const SvioSettings sv = read_svio_settings(*svio, *registries, 1);
      const KltTrackerSettings& k = sv.frontend;
      std::snprintf(
          line, sizeof(line), "svio frontend: %d-%d features on a %dx%d grid, stereo matching %s\n",
          k.min_features, k.max_features, k.grid_rows, k.grid_cols,
          k.stereo_matching == KltTrackerSettings::StereoMatching::kBootstrap ? "bootstrap"
                                                                              : "every_frame");
      report += line;
      const SlidingWindowSettings& w = sv.window;
      std::string factors;
      for (const WindowFactorSettings* f : {&w.imu, &w.left, &w.right, &w.depth, &w.prior}) {
        if (!f->enabled) continue;
        factors += (factors.empty() ? "" : ", ") + f->type;
        if (f == &w.left) factors += " (left)";
        if (f == &w.right) factors += " (right)";
      }
      std::snprintf(line, sizeof(line), "svio window: %d keyframes, factors: %s\n", w.keyframes,
                    factors.c_str());
      report += line;
      const SvioSettings::ImuNoiseScale& n = sv.imu_noise_scale;
      if (n.gyro_noise != 1.0 || n.accel_noise != 1.0 || n.gyro_random_walk != 1.0 ||
          n.accel_random_walk != 1.0) {
        std::snprintf(line, sizeof(line),
                      "svio IMU noise model: calibration x %g / %g (gyro / accel noise), x %g / "
                      "%g (gyro / accel random walk)\n",
                      n.gyro_noise, n.accel_noise, n.gyro_random_walk, n.accel_random_walk);
        report += line;
      }
    }
    std::printf("%s", report.c_str());
  } else {
    throw UsageError("--kind: unknown kind '" + kind +
                     "' (valid: pipeline, camchain, imu, euroc, tag_map, flight)");
  }
  std::printf("%s: ok\n", file.c_str());
  return 0;
}

}  // namespace fmc
