// fmc-svil run: the whole method (SVIO + ATM + weighted global pose graph) on
// a recorded flight (EuRoC/ASL folder, ROS1 bag) or a simulated one, online
// in timestamp order. Every output is written as it goes, so Ctrl-C or a
// fault midway leaves valid files of everything so far.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/core.hpp>
#include <sstream>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "apps/progress.hpp"
#include "apps/resource_monitor.hpp"
#include "apps/run_input.hpp"
#include "apps/run_outputs.hpp"
#include "apps/run_resume.hpp"
#include "apps/svio_log.hpp"
#include "core/error.hpp"
#include "core/json_string.hpp"
#include "core/output_file.hpp"
#include "eval/trajectory_metrics.hpp"
#include "graph/fmc_svil_pipeline.hpp"

namespace fmc {
namespace {

// The signal that stopped the run (SIGINT, SIGTERM), 0 while it goes on: the
// outputs are finished either way and the exit status is 128 + the signal.
volatile std::sig_atomic_t g_interrupted = 0;
constexpr double kResumeMarginS = 2.0;  // said in the error below
// A resumed window starts this long before the last logged frame (its
// output there is logged already), to hold keyframes and landmarks by then
// as the stopped run's did.
constexpr double kResumeWarmupS = 3.0;
void on_interrupt(int signal) { g_interrupted = signal; }

std::string git_revision() {
  const std::string command = std::string("git -C '") + FMC_SOURCE_DIR +
                              "' describe --always --dirty --abbrev=12 2>/dev/null";
  std::string out;
  if (std::FILE* pipe = popen(command.c_str(), "r")) {
    char buffer[128];
    while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) out += buffer;
    pclose(pipe);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out.empty() ? "unknown" : out;
}

std::string resolved_config(const std::string& pipeline_file, const RunInputOptions& options,
                            const RunInput& input, const std::string& command) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "run" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "git_revision" << YAML::Value << git_revision();
  out << YAML::Key << "command" << YAML::Value << command;
  out << YAML::Key << "pipeline" << YAML::Value << pipeline_file;
  out << YAML::Key << "input" << YAML::Value << input.stream->name();
  // What of the input the run read (a resumed run must read the same).
  out << YAML::Key << "duration_s" << YAML::Value << options.duration_s;
  out << YAML::Key << "start_s" << YAML::Value << options.start_s;
  out << YAML::Key << "faults" << YAML::Value << options.faults.value_or("none");
  out << YAML::Key << "camchain" << YAML::Value << input.camchain_source;
  out << YAML::Key << "imu" << YAML::Value << input.imu_source;
  out << YAML::Key << "tag_map" << YAML::Value
      << (input.tag_map_source.empty() ? "none" : input.tag_map_source);
  out << YAML::EndMap;
  // Every value the pipeline used, defaults included, in the pipeline's layout.
  const YAML::Node used = config_values_read(pipeline_file);
  for (const auto& entry : used) {
    if (entry.first.as<std::string>() == "extends") continue;  // resolved already
    out << YAML::Key << entry.first << YAML::Value << entry.second;
  }
  // And what the other files (calibration, tag map, simulator) gave.
  out << YAML::Key << "files_read" << YAML::Value << YAML::BeginMap;
  for (const std::string& file : config_files_read()) {
    if (file == pipeline_file) continue;
    out << YAML::Key << file << YAML::Value << config_values_read(file);
  }
  out << YAML::EndMap;
  out << YAML::EndMap;
  return "# Every value this run used (defaults included); rerun with the same revision.\n" +
         std::string(out.c_str()) + "\n";
}

struct RunTotals {
  std::size_t frames = 0;
  double wall_s = 0.0;
  std::map<std::string, long> atm_verdicts;  // ATM measurements by verdict
  // Frames SVIO could not estimate: in IMU gaps, after the IMU's last sample.
  long imu_gaps = 0, imu_gaps_bridged = 0, frames_in_imu_gaps = 0, frames_after_imu = 0,
       imu_spikes = 0, imu_clipped = 0;
  SvioOdometry::FrameStreamCounts frame_stream;
  // Injected faults (--faults, a simulator config's faults:), when any.
  std::vector<std::string> faults;
  FaultCounts fault_counts;
  std::optional<TimeNs> resumed_at;  // --resume: the frame the run went on from
  // Tags inside the window (fmc_svil_tight.yaml): keyframes whose corners the
  // window took, re-anchored on and dropped (its tag gate).
  long tag_keyframes = 0, tag_reanchors = 0, tag_keyframes_dropped = 0;
};

void write_timing(const std::string& path, const FmcSvilPipeline& pipeline, const RunTotals& r,
                  double flight_s) {
  const PipelineTiming& t = pipeline.timing();
  const double per_frame = 1e3 / static_cast<double>(std::max<std::size_t>(1, r.frames));
  // The online cost: frame stage (ATM beside the frontend) + backend + fusion.
  const double work_s =
      (pipeline.atm() ? t.frame_stage_s : t.frontend_s) + t.backend_s + t.fusion_s;
  std::ofstream out = open_output(path);
  out << "{\"frames\": " << r.frames
      << ", \"ms_per_frame\": {\"svio_frontend\": " << t.frontend_s * per_frame
      << ", \"svio_backend\": " << t.backend_s * per_frame << ", \"atm\": " << t.atm_s * per_frame
      << ", \"fusion\": " << t.fusion_s * per_frame
      << ", \"frame_stage\": " << t.frame_stage_s * per_frame << "}"
      << ", \"total_s\": {\"work\": " << work_s << ", \"wall\": " << r.wall_s << "}"
      << ", \"flight_s\": " << flight_s;
  if (const TagSearchPlanner* search = pipeline.tag_search()) {
    out << ", \"tag_search_frames\": {\"full\": " << search->full_frames()
        << ", \"regions\": " << search->region_frames()
        << ", \"skipped\": " << search->skipped_frames() << "}";
  }
  out << ", \"real_time_factor\": " << flight_s / std::max(work_s, 1e-9)
      << ", \"real_time_factor_wall\": " << flight_s / std::max(r.wall_s, 1e-9)
      << ", \"peak_resident_mib\": " << ResourceMonitor::peak_resident_mib() << "}\n";
  check_output(out, path);
}

// The run against ground truth: the global trajectory in the world frame
// with no alignment (it claims to be global), the smoothed one too, and SVIO
// aligned at its first pose (the paper's way). Each evaluated once.
struct RunEvaluation {
  EvaluationOptions none, origin;
  std::optional<EvaluationResult> online, smoothed, svio;
};

RunEvaluation evaluate_run(const Trajectory& truth, const Trajectory& online,
                           const Trajectory& smoothed, const Trajectory& svio) {
  RunEvaluation e;
  e.none.alignment = Alignment::kNone;
  e.origin.alignment = Alignment::kOrigin;
  if (online.size() >= 2) e.online = evaluate(truth, online, e.none);
  if (online.size() >= 2 && smoothed.size() >= 2) e.smoothed = evaluate(truth, smoothed, e.none);
  if (svio.size() >= 2) e.svio = evaluate(truth, svio, e.origin);
  return e;
}

void write_metrics(const std::string& path, const RunEvaluation& e, const RunTotals& r,
                   double flight_s, const SvioHealthTally& health) {
  std::string head = "{";
  if (e.online) {
    const std::string global = to_json(*e.online, e.none);
    head = global.substr(0, global.size() - 1) + ", ";  // extend the object
    if (e.smoothed) head += "\"smoothed\": " + to_json(*e.smoothed, e.none) + ", ";
  }
  std::ofstream out = open_output(path);
  out << head << "\"duration_s\": " << flight_s << ", \"frames\": " << r.frames;
  if (r.resumed_at) out << ", \"resumed_at_s\": " << format_seconds(*r.resumed_at);
  out << ", \"imu_gaps\": " << r.imu_gaps << ", \"imu_gaps_bridged\": " << r.imu_gaps_bridged
      << ", \"frames_in_imu_gaps\": " << r.frames_in_imu_gaps
      << ", \"frames_after_imu\": " << r.frames_after_imu << ", \"imu_spikes\": " << r.imu_spikes
      << ", \"imu_clipped\": " << r.imu_clipped;
  if (r.tag_keyframes + r.tag_keyframes_dropped > 0)
    out << ", \"window_tags\": {\"keyframes\": " << r.tag_keyframes
        << ", \"reanchors\": " << r.tag_reanchors << ", \"dropped\": " << r.tag_keyframes_dropped
        << "}";
  out << ", \"frame_stream\": {\"repeated\": " << r.frame_stream.repeated
      << ", \"out_of_order\": " << r.frame_stream.out_of_order
      << ", \"gaps\": " << r.frame_stream.gaps << ", \"missing\": " << r.frame_stream.missing
      << "}";
  if (!r.faults.empty()) {
    const FaultCounts& c = r.fault_counts;
    out << ", \"faults\": {\"injected\": [";
    for (std::size_t i = 0; i < r.faults.size(); ++i)
      out << (i > 0 ? ", " : "") << json_string(r.faults[i]);
    out << "], \"frames_dropped\": " << c.frames_dropped
        << ", \"frames_duplicated\": " << c.frames_duplicated
        << ", \"frames_reordered\": " << c.frames_reordered
        << ", \"frames_altered\": " << c.frames_altered
        << ", \"frames_occluded\": " << c.frames_occluded
        << ", \"frames_retimed\": " << c.frames_retimed << ", \"imu_dropped\": " << c.imu_dropped
        << ", \"imu_spiked\": " << c.imu_spiked << ", \"imu_clipped\": " << c.imu_clipped << "}";
  }
  if (!r.atm_verdicts.empty()) {
    out << ", \"atm\": {";
    const char* separator = "";
    for (const auto& [verdict, count] : r.atm_verdicts) {
      out << separator << '"' << verdict << "\": " << count;
      separator = ", ";
    }
    out << '}';
  }
  if (e.svio) {
    const std::string svio = to_json(*e.svio, e.origin);
    out << ", \"svio\": " << svio.substr(0, svio.size() - 1) << ", \"health\": " << health.json()
        << ", \"restarts\": " << health.restarts() << ", \"rebuilds\": " << health.rebuilds()
        << "}";
  }
  out << "}\n";
  check_output(out, path);
}

void print_table(const RunEvaluation& e) {
  std::printf(
      "\nAPE (m) against ground truth (FMC-SVIL: world frame, no alignment; SVIO: "
      "aligned at its first pose)\n%s\n",
      statistics_header().c_str());
  if (e.svio) std::printf("%s\n", format_statistics_row("SVIO", e.svio->ape).c_str());
  if (e.online)
    std::printf("%s\n", format_statistics_row("FMC-SVIL (online)", e.online->ape).c_str());
  if (e.smoothed)
    std::printf("%s\n", format_statistics_row("FMC-SVIL (smoothed)", e.smoothed->ape).c_str());
}

ArgParser run_arguments() {
  ArgParser args(
      "run PIPELINE",
      "FMC-SVIL end to end (paper Fig. 2): SVIO, the ATM on every stereo frame (beside the\n"
      "frontend; where the tag map and the last pose say a tag can be, atm.search) and the\n"
      "weighted global pose graph, online in timestamp order. --data is an\n"
      "EuRoC/ASL folder, a ROS1 bag or a simulator YAML (rendered on the fly). Writes, as it\n"
      "goes: DIR/trajectory.tum (global, world frame, each pose as output online),\n"
      "DIR/frames.csv (SVIO per frame: features, state, health and its signals),\n"
      "DIR/svio.tum (+ .cov, local IR frame), DIR/atm.tum (accepted fixes, + .cov when the\n"
      "estimator gives one), DIR/atm.csv (every\n"
      "frame's verdict, search and time), DIR/resources.csv (CPU, memory); at the end "
      "DIR/trajectory_smoothed.tum,\n"
      "DIR/T_world_IR.txt, DIR/config.resolved.yaml, DIR/timing.json and, with ground truth,\n"
      "DIR/metrics.json (APE, SVIO health, ATM verdict counts) and DIR/groundtruth.tum. Plots: "
      "scripts/plot_run.py DIR. Ctrl-C stops "
      "early and still writes all of them.");
  args.positional("PIPELINE", "pipeline YAML (configs/pipelines/fmc_svil.yaml)");
  args.option("data", "PATH",
              "EuRoC/ASL folder, ROS1 .bag, ROS 2 bag (rosbag2 directory, .db3 or .mcap), or "
              "simulator .yaml",
              std::nullopt, true);
  args.option("out", "DIR", "output directory (created)");
  args.option(
      "resume", "DIR",
      "in place of --out: go on with the run that stopped in DIR (Ctrl-C, a kill, a "
      "crash) from its last complete frame, with the same PIPELINE, --data and options "
      "(checked against DIR/config.resolved.yaml). Every per-frame file is cut back to "
      "that frame and continued; the global graph takes the logged odometry and fixes "
      "again; SVIO starts a fresh window from the state logged 3 s before (pose, "
      "velocity, biases). metrics.json's counters other than the health and the ATM's verdicts "
      "cover the part after resumed_at_s");
  args.option("tag-map", "FILE", "tag map (default: beside the data, else tag_map:)");
  add_run_input_arguments(args);
  args.option("threads", "N", "OpenCV threads for the frontend", "1");
  args.flag("verbose", "echo every config value read");
  args.flag("quiet", "no progress output");
  return args;
}

// What the run did, on stdout: frames, the input's gaps and IMU faults, SVIO's
// health, the ATM and the fusion, time per stage and the APE table.
void print_run_summary(const std::string& input_name, const FmcSvilPipeline& pipeline,
                       const RunTotals& totals, const SvioHealthTally& health, std::size_t poses,
                       double flight_s, double processed_s,
                       const std::optional<RunEvaluation>& evaluation, const std::string& out) {
  const PipelineTiming& t = pipeline.timing();
  const double per_frame = 1e3 / static_cast<double>(std::max<std::size_t>(1, totals.frames));
  std::printf("run on %s: %zu frames, %zu poses, %.1f s of flight%s\n", input_name.c_str(),
              totals.frames, poses, flight_s, g_interrupted ? " (interrupted)" : "");
  if (const auto& c = totals.frame_stream; c.gaps > 0)
    std::printf("  camera stream: %ld gaps, ~%ld frames missing\n", c.gaps, c.missing);
  if (totals.imu_spikes > 0)
    std::printf("  IMU: %ld single-sample spikes held out (svio.imu_spikes)\n", totals.imu_spikes);
  if (totals.imu_clipped > 0)
    std::printf("  IMU: %ld samples clipped at the sensor's range (saturated)\n",
                totals.imu_clipped);
  std::printf("  SVIO health: ok %.1f s, degraded %.1f s, %ld restarts, %ld rebuilds\n",
              health.seconds(SvioHealth::kOk), health.seconds(SvioHealth::kDegraded),
              health.restarts(), health.rebuilds());
  if (pipeline.fusing()) {
    const FusionStats& s = pipeline.fusion()->stats();
    std::printf(
        "  ATM: %ld frames, %ld fixes accepted; fusion: %d fixes attached, %d gated (%d by tilt), "
        "%d solves\n",
        pipeline.atm_frames(), pipeline.atm_accepted(), s.measurements_attached,
        s.measurements_gated, s.measurements_tilt_gated, s.solves);
    if (totals.tag_keyframes + totals.tag_keyframes_dropped > 0)
      std::printf(
          "  tags in the window: %ld keyframes took corners, %ld re-anchored, %ld dropped\n",
          totals.tag_keyframes, totals.tag_reanchors, totals.tag_keyframes_dropped);
    if (const TagSearchPlanner* search = pipeline.tag_search()) {
      std::printf("  tag search: %ld frames in full, %ld in predicted regions, %ld skipped\n",
                  search->full_frames(), search->region_frames(), search->skipped_frames());
    }
  }
  std::printf(
      "  per frame: frontend %.2f ms, backend %.2f ms, ATM %.2f ms (beside the frontend), "
      "fusion %.2f ms\n",
      t.frontend_s * per_frame, t.backend_s * per_frame, t.atm_s * per_frame,
      t.fusion_s * per_frame);
  std::printf("  wall %.1f s (real-time factor %.2f), peak resident %.1f MiB\n", totals.wall_s,
              processed_s / std::max(totals.wall_s, 1e-9), ResourceMonitor::peak_resident_mib());
  if (evaluation) print_table(*evaluation);
  std::printf("wrote %s/ (trajectory.tum, svio.tum, atm.tum, timing.json%s)\n", out.c_str(),
              evaluation ? ", metrics.json" : "");
}

// The progress line's detail: the flight time so far, the fixes, and the
// online error when the ground truth is there.
std::string progress_detail(const FmcSvilPipeline& pipeline, const Trajectory& online,
                            const Trajectory& svio, const Trajectory& ground_truth) {
  char detail[128] = "";
  const Trajectory& latest = pipeline.fusing() ? online : svio;
  if (!latest.empty()) {
    const double t = ns_to_seconds(latest.back().t - latest.front().t);
    Pose truth;
    if (pipeline.fusing() && !ground_truth.empty() &&
        interpolate_at(ground_truth, latest.back().t, &truth)) {
      std::snprintf(detail, sizeof detail, "t %.1f s, fixes %ld, error %.2f m", t,
                    pipeline.atm_accepted(), (latest.back().pose.p - truth.p).norm());
    } else {
      std::snprintf(detail, sizeof detail, "t %.1f s, fixes %ld", t, pipeline.atm_accepted());
    }
  }
  return detail;
}

// --resume: checks that DIR's run used this run's values, cuts its per-frame
// files back to the last complete frame and hands the pipeline what they
// logged (apps/run_resume.hpp); the trajectories, counters and health so far
// come back from them.
void resume_run(const std::string& out, const std::string& config_path,
                const std::string& config_text, bool log, FmcSvilPipeline* pipeline,
                Trajectory* online, Trajectory* svio, RunTotals* totals, SvioHealthTally* health) {
  std::ifstream logged_config(config_path);
  if (!logged_config)
    throw InputError(config_path + ": not found; --resume needs the folder of a run");
  std::stringstream logged;
  logged << logged_config.rdbuf();
  const std::string differs = resolved_config_difference(logged.str(), config_text);
  if (!differs.empty())
    throw UsageError(config_path + ": the run there used other values under '" + differs +
                     "'; resume it with its PIPELINE, --data and options (nothing was changed)");
  // Checked: now the files are cut back and read.
  RunResumePoint point = cut_back_for_resume(out, kResumeWarmupS);
  pipeline->resume(point.logged, point.state.t, point.warm_start, point.state.v_IR.norm(),
                   point.atm_frames);
  *online = point.online;
  *svio = point.logged.odometry;
  totals->atm_verdicts = point.atm_verdicts;
  totals->resumed_at = point.state.t;
  health->set_log(false);
  for (const SvioEstimate& e : point.frames) health->add(e);
  health->set_log(log);
  if (log)
    std::fprintf(stderr, "resuming %s at %s s (%zu frames logged, %zu fixes)\n", out.c_str(),
                 format_seconds(point.state.t).c_str(), point.frames.size(),
                 point.logged.fixes.size());
}

// Every event of the input through the pipeline and into the outputs, until
// the input ends or a signal (SIGINT, SIGTERM) stops the run.
void process_events(RunInput* input, FmcSvilPipeline* pipeline, RunOutputs* outputs,
                    RunTotals* totals, Trajectory* online, Trajectory* svio,
                    SvioHealthTally* health, bool quiet) {
  const ProgressLine progress("run", "frame", quiet);
  const std::size_t frames = input->stream->stereo_frames();
  while (!g_interrupted) {
    auto event = input->stream->next();
    if (!event) break;
    const bool stereo = event->kind == SensorEvent::Kind::kStereo;
    totals->frames += stereo;
    const PipelineOutput result = pipeline->process(*event);
    if (result.atm) {
      const AtmMeasurement& m = *result.atm;
      if (m.verdict == AtmVerdict::kScaleMismatch && totals->atm_verdicts["scale_mismatch"] == 0)
        std::fprintf(stderr,
                     "fmc-svil run: warning: %s: the stereo pair measures bundle %s's tags at %.2f "
                     "times their size in the tag map (a size in the wrong unit?); such fixes "
                     "are refused (atm.stereo_scale_gate)\n",
                     input->tag_map_source.c_str(), m.bundle.c_str(), m.stereo_scale);
      ++totals->atm_verdicts[to_string(m.verdict)];
      outputs->write(m, result);
    }
    for (const SvioEstimate& e : result.odometry) {
      outputs->write(e);
      svio->push_back({e.t, e.state.T_IR_imu});
      health->add(e);
    }
    for (const StampedPose& pose : result.world) {
      outputs->world.write(pose.t, pose.pose);
      online->push_back(pose);
    }
    if (stereo && (totals->frames % 30 == 0 || totals->frames == frames)) {
      progress.update(totals->frames, frames,
                      progress_detail(*pipeline, *online, *svio, input->ground_truth));
    }
  }
}

}  // namespace

int run_run(int argc, const char* const* argv) {
  ArgParser args = run_arguments();
  if (!args.parse(argc, argv)) return 0;
  set_config_echo(args.flag_set("verbose"));
  if (args.get_int("threads") < 1) throw UsageError("--threads must be at least 1");
  cv::setNumThreads(args.get_int("threads"));

  const std::string pipeline_file = args.get("PIPELINE");
  const ConfigNode pipeline_config = ConfigNode::load_file(pipeline_file, pipeline_overrides(args));
  auto registries = make_registries();
  registries->load_plugins(pipeline_config);
  if (args.find("out").has_value() == args.find("resume").has_value())
    throw UsageError("give --out DIR (a new run) or --resume DIR (go on with one), one of them");
  const bool resuming = args.find("resume").has_value();
  const std::string out = resuming ? args.get("resume") : args.get("out");
  std::optional<TimeNs> resume_t;
  RunInputOptions input_options = run_input_options(args, &pipeline_config);
  input_options.data = args.get("data");
  if (resuming) {
    resume_t = resume_stamp(out);
    // The warm start's frame with a margin of IMU before it.
    input_options.start_at = *resume_t - seconds_to_ns(kResumeWarmupS + kResumeMarginS);
  }
  RunInput input = open_run_input(input_options);
  if (resuming && !(std::abs(input.cameras.cameras[0].timeshift_cam_imu_s) < kResumeMarginS))
    throw UsageError(
        "--resume: the camera-IMU time shift (timeshift_cam_imu) is beyond the 2 s the input is "
        "read from before the frame");
  if (!args.flag_set("quiet")) std::fprintf(stderr, "%s\n", calibration_line(input).c_str());
  RunTotals totals;
  for (const Fault& f : input.faults.faults) {
    totals.faults.push_back(describe(f));
    if (!args.flag_set("quiet"))
      std::fprintf(stderr, "fault injected (%s): %s\n", input.faults_source.c_str(),
                   totals.faults.back().c_str());
  }
  FmcSvilPipeline pipeline(pipeline_config, input.cameras, input.imu, input.tag_map, *registries);

  std::string command = "fmc-svil run";
  for (int i = 0; i < argc; ++i) command += " " + shell_quoted(argv[i]);
  const std::string config_text =
      resolved_config(pipeline_config.file(), input_options, input, command);
  const std::string config_path = out + "/config.resolved.yaml";
  Trajectory online, svio;
  SvioHealthTally health(!args.flag_set("quiet"));
  if (resuming) {
    resume_run(out, config_path, config_text, !args.flag_set("quiet"), &pipeline, &online, &svio,
               &totals, &health);
  } else {
    std::filesystem::create_directories(out);
    write_output_file(config_path, config_text);
    // For evaluation and plots only; nothing in the run reads it.
    if (!input.ground_truth.empty()) write_tum(out + "/groundtruth.tum", input.ground_truth);
  }
  ResourceMonitor resources(out + "/resources.csv", 0.5, resuming);
  RunOutputs outputs(out, resuming);
  if (resuming && pipeline.fusing()) {
    // The online pose of the last logged frame, when the stop came before it
    // was written.
    const Trajectory& replayed = pipeline.fusion()->online_trajectory();
    if (!replayed.empty() && (online.empty() || replayed.back().t > online.back().t) &&
        replayed.back().t <= *resume_t) {
      outputs.world.write(replayed.back().t, replayed.back().pose);
      online.push_back(replayed.back());
    }
  }

  const auto wall0 = std::chrono::steady_clock::now();
  g_interrupted = 0;
  const auto previous_sigint = std::signal(SIGINT, on_interrupt);
  const auto previous_sigterm = std::signal(SIGTERM, on_interrupt);
  std::optional<std::string> fault;
  try {
    process_events(&input, &pipeline, &outputs, &totals, &online, &svio, &health,
                   args.flag_set("quiet"));
    pipeline.finish();
  } catch (const std::exception& e) {
    fault = e.what();  // finish the outputs first: they hold everything so far
  }
  std::signal(SIGINT, previous_sigint);
  std::signal(SIGTERM, previous_sigterm);
  totals.imu_gaps = pipeline.svio().imu_gaps();
  totals.imu_gaps_bridged = pipeline.svio().imu_gaps_bridged();
  totals.frames_in_imu_gaps = pipeline.svio().frames_dropped_in_imu_gaps();
  totals.frames_after_imu = pipeline.svio().frames_waiting_for_imu();
  totals.frame_stream = pipeline.svio().frame_stream_counts();
  totals.imu_spikes = pipeline.svio().imu_spikes();
  totals.imu_clipped = pipeline.svio().imu_clipped();
  const SlidingWindowStatistics& window = pipeline.svio().window().statistics();
  totals.tag_keyframes = window.tag_keyframes_taken;
  totals.tag_reanchors = window.tag_reanchors;
  totals.tag_keyframes_dropped = window.tag_keyframes_dropped;
  if (input.fault_stream != nullptr) totals.fault_counts = input.fault_stream->counts();
  if (const auto& c = totals.frame_stream; c.repeated + c.out_of_order > 0)
    std::fprintf(stderr,
                 "fmc-svil run: warning: %s: %ld frames repeated a stamp and %ld came out of "
                 "order; skipped (metrics.json frame_stream)\n",
                 input.stream->name().c_str(), c.repeated, c.out_of_order);
  if (const std::string unestimated = pipeline.svio().unestimated_frames_summary();
      !unestimated.empty())
    std::fprintf(stderr, "fmc-svil run: warning: %s\n", unestimated.c_str());
  totals.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const double flight_s = svio.size() >= 2 ? ns_to_seconds(svio.back().t - svio.front().t) : 0.0;

  Trajectory smoothed;
  if (const GlobalPoseGraph* graph = pipeline.fusion()) {
    smoothed = graph->trajectory();
    write_tum(out + "/trajectory_smoothed.tum", smoothed);
    write_T_world_IR(out + "/T_world_IR.txt", graph->T_world_IR());
  }
  // A resumed run's timing is of the part it processed.
  const double processed_s = totals.resumed_at && !svio.empty()
                                 ? ns_to_seconds(svio.back().t - *totals.resumed_at)
                                 : flight_s;
  write_timing(out + "/timing.json", pipeline, totals, processed_s);
  std::optional<RunEvaluation> evaluation;
  if (!input.ground_truth.empty() && svio.size() >= 2) {
    evaluation = evaluate_run(input.ground_truth, online, smoothed, svio);
    write_metrics(out + "/metrics.json", *evaluation, totals, flight_s, health);
  }
  if (fault) throw Error(*fault + " (outputs so far are in " + out + ")");
  outputs.finish();
  resources.check();

  print_run_summary(input.stream->name(), pipeline, totals, health, svio.size(), flight_s,
                    processed_s, evaluation, out);
  return g_interrupted ? 128 + g_interrupted : 0;
}

}  // namespace fmc
