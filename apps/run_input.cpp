#include "apps/run_input.hpp"

#include <algorithm>
#include <filesystem>

#include "apps/arg_parser.hpp"
#include "core/error.hpp"
#include "core/euroc_calibration.hpp"
#include "frontends/ros2_bag_stream.hpp"
#include "frontends/ros_bag.hpp"
#include "frontends/rosbag2.hpp"
#include "graph/fmc_svil_pipeline.hpp"
#include "sim/simulated_stream.hpp"

namespace fmc {
namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The file for `key`: the explicit option, else `beside` when it exists, else
// the pipeline's `section.key` (relative to the pipeline file), else none.
std::optional<std::string> choose(const std::optional<std::string>& explicit_path,
                                  const std::string& beside, const ConfigNode* pipeline,
                                  const std::string& section, const std::string& key) {
  if (explicit_path) return explicit_path;
  if (!beside.empty() && file_exists(beside)) return beside;
  if (pipeline == nullptr || !pipeline->has(section)) return std::nullopt;
  const ConfigNode node = (*pipeline)[section];
  const ConfigNode value = key.empty() ? node : node[key];
  return resolve_path(pipeline->directory(), value.as<std::string>());
}

std::string required(const std::optional<std::string>& path, const std::string& what,
                     const std::string& data) {
  if (!path) {
    throw InputError(data + ": no " + what + " found beside the data; give --" + what +
                     " or set it in the pipeline's sensors: section");
  }
  return *path;
}

void load_calibration(RunInput& in, const RunInputOptions& o, const std::string& dir) {
  // Kalibr files given or beside the data win; then an EuRoC/ASL folder's own
  // sensor.yaml files; then the pipeline's sensors: section.
  const bool own = file_exists(dir + "/mav0/cam0/sensor.yaml");
  const ConfigNode* fallback = own ? nullptr : o.pipeline;
  const auto camchain = choose(o.camchain, dir + "/camchain.yaml", fallback, "sensors", "camchain");
  const auto imu = choose(o.imu, dir + "/imu.yaml", fallback, "sensors", "imu");
  std::optional<EurocCalibration> euroc;
  if (own && (!camchain || !imu)) euroc = read_euroc_calibration(dir);
  if (camchain) {
    in.camchain_source = *camchain;
    in.cameras = read_camchain_file(in.camchain_source);
  } else if (euroc) {
    in.camchain_source = euroc->source;
    in.cameras = euroc->cameras;
  } else {
    required(camchain, "camchain", o.data);
  }
  if (imu) {
    in.imu_source = *imu;
    in.imu = read_imu_calibration_file(in.imu_source);
  } else if (euroc) {
    in.imu_source = euroc->source;
    in.imu = euroc->imu;
  } else {
    required(imu, "imu", o.data);
  }
  if (in.cameras.cameras.size() < 2)
    throw InputError(in.camchain_source + ": two cameras (cam0, cam1) are needed");
  if (const auto map = choose(o.tag_map, dir + "/tag_map.yaml", o.pipeline, "tag_map", "")) {
    in.tag_map_source = *map;
    in.tag_map = read_tag_map_file(*map);
  }
}

BagTopics bag_topics(const RunInput& in, const ConfigNode* pipeline) {
  BagTopics topics{in.cameras.cameras[0].rostopic, in.cameras.cameras[1].rostopic, in.imu.rostopic};
  if (pipeline != nullptr && pipeline->has("sensors")) {
    if (const auto t = (*pipeline)["sensors"].find("topics")) {
      t->expect_keys({"cam0", "cam1", "imu"});
      topics.cam0 = t->get_or("cam0", topics.cam0);
      topics.cam1 = t->get_or("cam1", topics.cam1);
      topics.imu = t->get_or("imu", topics.imu);
    }
  }
  return topics;
}

}  // namespace

std::string calibration_line(const RunInput& input) {
  return input.camchain_source == input.imu_source
             ? "calibration: cameras and IMU from " + input.camchain_source
             : "calibration: cameras from " + input.camchain_source + ", IMU from " +
                   input.imu_source;
}

namespace {
RunInput open_whole_run_input(const RunInputOptions& o) {
  RunInput in;
  const std::string& data = o.data;
  const std::vector<std::string> sources =
      o.pipeline ? external_measurement_sources(*o.pipeline) : std::vector<std::string>{};
  // Other sensors' readings come from an EuRoC/ASL folder's mav0/SOURCE/.
  const auto no_sources_in = [&](const std::string& kind) {
    if (!sources.empty())
      throw InputError(data + ": the pipeline's factors take readings of source '" +
                       sources.front() + "', which " + kind +
                       " inputs do not carry (an EuRoC/ASL folder does, in mav0/" +
                       sources.front() + "/data.csv)");
  };
  {
    // Read by name, not opened first: a named pipe would block its reader.
    std::error_code error;
    const auto type = std::filesystem::status(data, error).type();
    if (!error && type != std::filesystem::file_type::regular &&
        type != std::filesystem::file_type::directory)
      throw InputError(data + ": not a file or directory (a pipe, socket or device: the input " +
                       "is read more than once, give a file)");
  }
  if (is_ros2_bag(data)) {
    no_sources_in("ROS 2 bag");
    in.kind = "ros2";
    // The calibration beside the bag: in its directory, else one up (the
    // simulator writes DIR/flight_ros2/ beside DIR/camchain.yaml).
    namespace fs = std::filesystem;
    fs::path dir = fs::is_directory(data) ? fs::path(data) : fs::path(data).parent_path();
    if (dir.empty()) dir = ".";
    if (!file_exists((dir / "camchain.yaml").string()) &&
        file_exists((dir.parent_path() / "camchain.yaml").string()))
      dir = dir.parent_path();
    load_calibration(in, o, dir.string());
    const auto& cam = in.cameras.cameras[0];
    in.stream = open_ros2_bag_stream(data, bag_topics(in, o.pipeline), cam.width, cam.height);
    in.ground_truth = read_ros2_bag_poses(data, "/groundtruth");
    return in;
  }
  if (std::filesystem::is_directory(data)) {
    in.kind = "euroc";
    load_calibration(in, o, data);
    const auto& cam = in.cameras.cameras[0];
    in.stream = open_euroc_stream(data, cam.width, cam.height, sources);
    const std::string gt = data + "/mav0/state_groundtruth_estimate0/data.csv";
    if (file_exists(gt)) in.ground_truth = read_euroc_csv(gt);
    return in;
  }
  if (!file_exists(data)) throw InputError(data + ": no such file or directory");
  if (ends_with(data, ".bag")) {
    no_sources_in("ROS1 bag");
    in.kind = "bag";
    const std::string dir = std::filesystem::path(data).parent_path().string();
    load_calibration(in, o, dir.empty() ? "." : dir);
    const auto& cam = in.cameras.cameras[0];
    in.stream = open_bag_stream(data, bag_topics(in, o.pipeline), cam.width, cam.height);
    for (const std::string& line : list_bag_topics(data)) {
      if (line.rfind("/groundtruth ", 0) == 0)
        in.ground_truth = read_bag_poses(data, "/groundtruth");
    }
    return in;
  }
  if (ends_with(data, ".yaml") || ends_with(data, ".yml")) {
    no_sources_in("simulated");
    in.kind = "sim";
    const ConfigNode root = ConfigNode::load_file(data, o.simulator_overrides);
    const SimulationConfig config = read_simulation_config(root);
    if (root.has("faults")) {
      in.faults = read_fault_plan(root["faults"], config.seed);
      in.faults_source = data;
    }
    auto flight = std::make_shared<const SimulatedFlight>(config, o.duration_s);
    in.cameras = config.cameras;
    in.imu = config.imu_calibration;
    in.camchain_source = in.imu_source = data + " (simulated)";
    if (o.tag_map) {
      in.tag_map = read_tag_map_file(*o.tag_map);
      in.tag_map_source = *o.tag_map;
    } else {
      in.tag_map = flight->world().mapped_tags;
      in.tag_map_source = data + " (the simulated world's map)";
    }
    in.true_tags = flight->world().true_tags;
    for (const GroundTruthState& s : flight->ground_truth())
      in.ground_truth.push_back({s.t, s.T_world_body});
    double start_s = o.start_s;
    if (o.start_at && !flight->imu().empty())
      start_s = std::max(0.0, ns_to_seconds(*o.start_at - flight->imu().front().t));
    in.stream = std::make_unique<SimulatedFlightStream>(flight, "sim:" + data, start_s);
    return in;
  }
  throw InputError(data +
                   ": not a directory (EuRoC/ASL or rosbag2), a .bag, .db3, .mcap or a "
                   "simulator .yaml");
}
}  // namespace

RunInput open_run_input(const RunInputOptions& o) {
  RunInput in = open_whole_run_input(o);
  // The simulator renders only its first duration_s and starts late itself
  // (no frames rendered for nothing); a recording is cut here, its end
  // first, as the simulator's, from the flight's start.
  if (o.duration_s > 0.0 && in.kind != "sim")
    in.stream = keep_first(std::move(in.stream), o.duration_s);
  if (o.start_s > 0.0 && in.kind != "sim") in.stream = skip_start(std::move(in.stream), o.start_s);
  if (o.start_at && in.kind != "sim") in.stream = skip_until(std::move(in.stream), *o.start_at);
  if (o.faults) {
    // Without a seed of its own, the plan draws from the pipeline's.
    const int seed = o.pipeline != nullptr ? o.pipeline->get_or("seed", 1) : 1;
    in.faults = read_fault_plan_file(*o.faults, static_cast<unsigned long long>(std::max(0, seed)));
    in.faults_source = *o.faults;
  }
  if (in.faults.empty()) return in;
  for (const Fault& f : in.faults.faults) {
    if (is_map_fault(f.type) && !in.tag_map)
      throw InputError(f.where + ": " + to_string(f.type) +
                       " changes the tag map; this run has none");
  }
  FaultScene scene;
  scene.cameras = in.cameras;
  scene.T_world_imu = in.ground_truth;
  if (in.true_tags)
    scene.world_tags = *in.true_tags;
  else if (in.tag_map)
    scene.world_tags = *in.tag_map;
  if (in.tag_map) {
    in.tag_map = apply_map_faults(*in.tag_map, in.faults);
    in.tag_map_source += " (with the tag faults of " + in.faults_source + ")";
  }
  if (in.faults.has_stream_faults()) {
    auto faulty =
        std::make_unique<FaultInjectingStream>(std::move(in.stream), in.faults, std::move(scene));
    in.fault_stream = faulty.get();
    in.stream = std::move(faulty);
  }
  return in;
}

namespace {
std::vector<ConfigOverride> parsed_overrides(const ArgParser& args, const std::string& option) {
  std::vector<ConfigOverride> out;
  for (const std::string& text : args.get_all(option)) out.push_back(ConfigOverride::parse(text));
  return out;
}
}  // namespace

void add_pipeline_override_argument(ArgParser& args) {
  args.repeated_option("set", "KEY=VALUE",
                       "override a pipeline value, e.g. svio.window.keyframes=15 or "
                       "fusion.factors[absolute_pose].weight.value=0.5");
}

void add_run_input_arguments(ArgParser& args) {
  args.option("camchain", "FILE", "Kalibr camchain (default: beside the data, else sensors:)");
  args.option("imu", "FILE", "Kalibr imu.yaml (default: beside the data, else sensors:)");
  args.option("duration", "S",
              "the input's first S seconds (of a recording, from its first sample; of a "
              "simulated flight, from its start)");
  args.option("start", "S",
              "skip the input's first S seconds, as a recording cut mid-flight (the simulator "
              "renders from S on; SVIO then starts dynamic, svio.initialization.mode)");
  args.option("faults", "FILE",
              "inject the faults listed in FILE (faults: [{type: frame_drops, start_s: 30, "
              "duration_s: 1, probability: 1}, ...], seed:) into the input, in place of a "
              "simulator config's faults: (sim/fault_injection.hpp lists the types)");
  add_pipeline_override_argument(args);
  args.repeated_option("sim-set", "KEY=VALUE",
                       "simulator only: override a simulator value, e.g. render.lighting=cloudy");
}

RunInputOptions run_input_options(const ArgParser& args, const ConfigNode* pipeline) {
  RunInputOptions o;
  if (args.find("camchain")) o.camchain = args.get("camchain");
  if (args.find("imu")) o.imu = args.get("imu");
  if (args.find("tag-map")) o.tag_map = args.get("tag-map");
  o.duration_s = args.find("duration") ? args.get_double("duration") : 0.0;
  if (o.duration_s < 0.0) throw UsageError("--duration must not be negative");
  o.start_s = args.find("start") ? args.get_double("start") : 0.0;
  if (!(o.start_s >= 0.0)) throw UsageError("--start must not be negative");
  if (o.duration_s > 0.0 && o.start_s >= o.duration_s)
    throw UsageError("--start must be before the end of --duration");
  o.simulator_overrides = parsed_overrides(args, "sim-set");
  if (args.find("faults")) o.faults = args.get("faults");
  o.pipeline = pipeline;
  return o;
}

std::vector<ConfigOverride> pipeline_overrides(const ArgParser& args) {
  return parsed_overrides(args, "set");
}

}  // namespace fmc
