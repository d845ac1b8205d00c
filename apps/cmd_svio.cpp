// fmc-svil svio: SVIO alone on a simulated flight (streamed, no images on
// disk) or an EuRoC/ASL folder; the local trajectory in IR, its accuracy
// against ground truth aligned at the first pose only (the paper's way), and
// the per-frame cost of the frontend and the backend.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "apps/progress.hpp"
#include "apps/resource_monitor.hpp"
#include "apps/run_input.hpp"
#include "apps/svio_log.hpp"
#include "core/error.hpp"
#include "core/output_file.hpp"
#include "core/trajectory_io.hpp"
#include "eval/trajectory_metrics.hpp"
#include "graph/svio/svio_odometry.hpp"
#include "sim/simulated_stream.hpp"

namespace fmc {

namespace {

ArgParser svio_arguments() {
  ArgParser args(
      "svio PIPELINE",
      "Runs SVIO alone (paper Sec. 3.2: KLT frontend, stationary initialisation, sliding\n"
      "window with IMU and stereo reprojection factors and marginalisation) on a simulated\n"
      "flight (--sim, rendered on the fly) or an EuRoC/ASL folder (--data). Writes\n"
      "DIR/svio.tum (IMU poses in IR, flushed as it goes), DIR/svio.cov (covariance of the\n"
      "motion since the previous pose, 36 values, [p, theta]), with --imu-rate\n"
      "DIR/svio_imu.tum (propagated at every IMU sample), DIR/timing.json and, with ground truth, "
      "DIR/metrics.json (APE\n"
      "aligned at the first pose only).");
  args.positional("PIPELINE", "pipeline YAML with an svio: section (configs/pipelines/)");
  args.option("sim", "CONFIG", "simulator YAML (configs/sim/); streamed, no images on disk");
  args.option("data", "PATH",
              "EuRoC/ASL folder (mav0/cam0, cam1, imu0), ROS1 .bag or ROS 2 bag (rosbag2 "
              "directory, .db3, .mcap)");
  add_run_input_arguments(args);
  args.option("out", "DIR", "output directory (created)", std::nullopt, true);
  args.flag("imu-rate", "also write DIR/svio_imu.tum at the IMU rate");
  args.flag("frame-log",
            "also write DIR/frames.csv: per frame keyframe, features tracked, landmarks used, "
            "frontend and backend ms, velocity (IR), the accelerometer and gyro biases, and the "
            "frontend's account (stereo matches, features lost in tracking and to RANSAC, new "
            "ones, keyframe parallax and track ratio), the window's health (ok, degraded, "
            "diverged) and the signals it was judged from");
  args.flag("landmark-log",
            "also write DIR/landmarks.csv: after each keyframe solve, every landmark of the window "
            "(id, anchor frame, bearing, depth, position in IR, views, reprojection RMS in px)");
  args.option("threads", "N", "OpenCV threads for the frontend (1: the one-core benchmark)", "1");
  args.flag("verbose", "echo every config value read");
  args.flag("quiet", "no progress output");
  return args;
}

// One keyframe solve's landmarks as rows of landmarks.csv.
void write_landmark_rows(std::ostream* out, TimeNs t,
                         const std::vector<WindowLandmark>& landmarks) {
  for (const WindowLandmark& l : landmarks) {
    *out << format_seconds(t) << ',' << l.id << ',' << format_seconds(l.anchor_t) << ','
         << l.bearing.x() << ',' << l.bearing.y() << ',' << l.depth_m << ',' << l.p_IR.x() << ','
         << l.p_IR.y() << ',' << l.p_IR.z() << ',' << l.other_frames << ',' << l.right_views << ','
         << l.rms_px << '\n';
  }
}

// Against the ground truth, aligned at the first pose: the APE table and the
// final drift on stdout, metrics.json (with the health) and drift.json.
void write_svio_evaluation(const Trajectory& ground_truth, const Trajectory& estimated,
                           const SvioHealthTally& health, const std::string& out) {
  EvaluationOptions options;
  options.alignment = Alignment::kOrigin;
  const EvaluationResult result = evaluate(ground_truth, estimated, options);
  Pose last_truth;
  interpolate_at(ground_truth, estimated.back().t, &last_truth);
  const Pose aligned_last(result.alignment.apply(estimated.back().pose.p), estimated.back().pose.q);
  const double final_drift = (aligned_last.p - last_truth.p).norm();
  std::printf("  APE (aligned at the first pose): %s\n", statistics_header().c_str());
  std::printf("  %s\n", format_statistics_row("svio", result.ape).c_str());
  // A percentage of a path under a metre (a hover, a short cut) says nothing.
  const bool drift_percent_defined = result.path_length_m >= 1.0;
  const double drift_percent = 100.0 * final_drift / std::max(result.path_length_m, 1e-9);
  if (drift_percent_defined)
    std::printf("  path %.1f m, final drift %.3f m = %.2f %% of distance\n", result.path_length_m,
                final_drift, drift_percent);
  else
    std::printf("  path %.2f m, final drift %.3f m (no percentage: the path is under 1 m)\n",
                result.path_length_m, final_drift);
  const std::string ape = to_json(result, options);
  write_output_file(out + "/metrics.json",
                    ape.substr(0, ape.size() - 1) + ", \"health\": " + health.json() + "}\n");
  std::ofstream drift = open_output(out + "/drift.json");
  drift << "{\"final_drift_m\": " << final_drift << ", \"path_length_m\": " << result.path_length_m
        << ", \"final_drift_percent\": ";
  if (drift_percent_defined)
    drift << drift_percent;
  else
    drift << "null";
  drift << "}\n";
  check_output(drift, out + "/drift.json");
}

}  // namespace

int run_svio(int argc, const char* const* argv) {
  ArgParser args = svio_arguments();
  if (!args.parse(argc, argv)) return 0;
  set_config_echo(args.flag_set("verbose"));
  if (args.get_int("threads") < 1) throw UsageError("--threads must be at least 1");
  cv::setNumThreads(args.get_int("threads"));
  if (args.find("sim") && args.find("data")) throw UsageError("give --sim or --data, not both");

  const ConfigNode pipeline = ConfigNode::load_file(args.get("PIPELINE"), pipeline_overrides(args));
  auto registries = make_registries();
  registries->load_plugins(pipeline);
  const auto seed = static_cast<unsigned long long>(pipeline.get_or("seed", 1));
  const SvioSettings settings = pipeline.has("svio")
                                    ? read_svio_settings(pipeline["svio"], *registries, seed)
                                    : SvioSettings{};
  if (!args.find("sim") && !args.find("data")) throw UsageError("give --sim CONFIG or --data DIR");
  RunInputOptions input_options = run_input_options(args, &pipeline);
  input_options.data = args.find("sim") ? args.get("sim") : args.get("data");
  RunInput input = open_run_input(input_options);
  if (!args.flag_set("quiet")) std::fprintf(stderr, "%s\n", calibration_line(input).c_str());
  SvioOdometry odometry(settings, input.cameras, input.imu, *registries);

  const std::string out = args.get("out");
  std::filesystem::create_directories(out);
  TumWriter trajectory(out + "/svio.tum");
  std::optional<TumWriter> imu_rate;
  if (args.flag_set("imu-rate")) imu_rate.emplace(out + "/svio_imu.tum");
  std::optional<SvioFrameLog> frame_log;
  if (args.flag_set("frame-log")) frame_log.emplace(out + "/frames.csv");
  SvioHealthTally health(!args.flag_set("quiet"));
  std::optional<std::ofstream> landmark_log;
  if (args.flag_set("landmark-log")) {
    landmark_log.emplace(open_output(out + "/landmarks.csv"));
    *landmark_log << "t_s,id,anchor_t_s,bearing_x,bearing_y,depth_m,x,y,z,other_frames,"
                     "right_views,rms_px\n";
  }
  std::ofstream covariance = open_output(out + "/svio.cov");
  Trajectory estimated;
  const ProgressLine progress("svio", "frame", args.flag_set("quiet"));
  const std::size_t frames = input.stream->stereo_frames();
  std::size_t frame = 0;
  double frontend_s = 0.0, backend_s = 0.0, worst_frame_s = 0.0;
  long keyframes = 0, reinitializations = 0;
  const auto wall0 = std::chrono::steady_clock::now();
  while (auto event = input.stream->next()) {
    if (event->kind == SensorEvent::Kind::kStereo) ++frame;
    for (const SvioEstimate& e : odometry.process(*event)) {
      trajectory.write(e.t, e.state.T_IR_imu);
      write_covariance_line(covariance, e.t, e.relative_covariance);
      check_output(covariance, out + "/svio.cov");  // whole lines if the run is killed
      estimated.push_back({e.t, e.state.T_IR_imu});
      if (frame_log) frame_log->write(e);
      health.add(e);
      if (landmark_log && e.keyframe) {
        write_landmark_rows(&*landmark_log, e.t, odometry.window().window_landmarks());
        check_output(*landmark_log, out + "/landmarks.csv");
      }
      frontend_s += e.frontend_s;
      backend_s += e.backend_s;
      worst_frame_s = std::max(worst_frame_s, e.frontend_s + e.backend_s);
      keyframes += e.keyframe;
      reinitializations += e.reinitialized;
    }
    if (imu_rate && event->kind == SensorEvent::Kind::kImu && odometry.imu_rate_state() &&
        odometry.imu_rate_state()->t == event->imu.t)
      imu_rate->write(event->imu.t, odometry.imu_rate_state()->T_IR_imu);
    if (event->kind == SensorEvent::Kind::kStereo && (frame % 30 == 0 || frame == frames)) {
      char detail[96] = "";
      if (!estimated.empty())
        std::snprintf(detail, sizeof detail, "t %.1f s, %ld keyframes",
                      ns_to_seconds(estimated.back().t - estimated.front().t), keyframes);
      progress.update(frame, frames, detail);
    }
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (const std::string unestimated = odometry.unestimated_frames_summary(); !unestimated.empty())
    std::fprintf(stderr, "fmc-svil svio: warning: %s\n", unestimated.c_str());
  check_output(covariance, out + "/svio.cov");
  if (landmark_log) check_output(*landmark_log, out + "/landmarks.csv");
  if (frame_log) frame_log->flush();
  if (estimated.size() < 2)
    throw Error("svio: fewer than two frames estimated (no stationary start?)");
  const double flight_s = ns_to_seconds(estimated.back().t - estimated.front().t);
  const double per_frame_ms = 1e3 / static_cast<double>(estimated.size());
  const double svio_s = frontend_s + backend_s;
  const auto& stats = odometry.window().statistics();
  std::printf("svio on %s: %zu frames (%ld before initialisation), %.1f s\n",
              input.stream->name().c_str(), estimated.size(), odometry.frames_dropped_before_init(),
              flight_s);
  std::printf("  keyframes %ld, window solves %ld, marginalisations %ld, reinitialisations %ld\n",
              stats.keyframes, stats.window_solves, stats.marginalizations,
              stats.reinitializations);
  std::printf(
      "  health: ok %.1f s, degraded %.1f s, %ld restarts (%ld by the health monitor), %ld "
      "rebuilds\n",
      health.seconds(SvioHealth::kOk), health.seconds(SvioHealth::kDegraded), health.restarts(),
      stats.health_restarts, health.rebuilds());
  if (!odometry.window().settings().measurement_factors.empty())
    std::printf("  other sensors' readings: %ld tied to keyframes, %ld unused\n",
                stats.measurements_attached, stats.measurements_unused);
  std::printf("  per frame: frontend %.2f ms, backend %.2f ms, worst %.1f ms\n",
              frontend_s * per_frame_ms, backend_s * per_frame_ms, 1e3 * worst_frame_s);
  std::printf("  real-time factor %.2f (SVIO work only, one thread), wall %.1f s\n",
              flight_s / std::max(svio_s, 1e-9), wall_s);
  std::printf("  peak resident %.1f MiB (includes the input)\n",
              ResourceMonitor::peak_resident_mib());
  {
    std::ofstream timing = open_output(out + "/timing.json");
    timing << "{\"frames\": " << estimated.size()
           << ", \"frontend_ms_per_frame\": " << frontend_s * per_frame_ms
           << ", \"backend_ms_per_frame\": " << backend_s * per_frame_ms
           << ", \"worst_frame_ms\": " << 1e3 * worst_frame_s
           << ", \"real_time_factor\": " << flight_s / std::max(svio_s, 1e-9)
           << ", \"wall_s\": " << wall_s
           << ", \"peak_resident_mib\": " << ResourceMonitor::peak_resident_mib()
           << ", \"keyframes\": " << stats.keyframes
           << ", \"reinitializations\": " << stats.reinitializations
           << ", \"health\": " << health.json() << "}\n";
    check_output(timing, out + "/timing.json");
  }
  if (!input.ground_truth.empty())
    write_svio_evaluation(input.ground_truth, estimated, health, out);
  return 0;
}

}  // namespace fmc
