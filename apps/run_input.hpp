// The recorded or simulated flight a run consumes, opened from one path:
//   a directory          an EuRoC/ASL folder (mav0/cam0, cam1, imu0), with
//                        DIR/camchain.yaml, DIR/imu.yaml, DIR/tag_map.yaml
//                        and ground truth when present;
//   FILE.bag             a ROS1 bag (topics from the pipeline's sensors.topics,
//                        else the calibration files' rostopic), calibration
//                        and tag map beside it or from the pipeline;
//   FILE.yaml            a simulator config, rendered on the fly.
// Explicit files (--camchain, --imu, --tag-map) win over those found beside
// the data, which win over the pipeline's `sensors:` and `tag_map:` keys.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.hpp"
#include "core/config.hpp"
#include "core/tag_map.hpp"
#include "core/trajectory_io.hpp"
#include "frontends/sensor_stream.hpp"
#include "sim/fault_injection.hpp"

namespace fmc {

struct RunInputOptions {
  std::string data;  // the path
  std::optional<std::string> camchain, imu, tag_map;
  double duration_s = 0.0;                          // the input's first S seconds (0: all)
  double start_s = 0.0;                             // the first S seconds skipped (cut mid-flight)
  std::optional<TimeNs> start_at;                   // or every event before this stamp (resume)
  std::vector<ConfigOverride> simulator_overrides;  // simulator only: --sim-set KEY=VALUE
  std::optional<std::string> faults;     // --faults FILE (in place of a simulator config's faults:)
  const ConfigNode* pipeline = nullptr;  // for sensors: and tag_map:
};

struct RunInput {
  std::string kind;  // "euroc", "bag" or "sim"
  std::unique_ptr<SensorStream> stream;
  CameraChain cameras;
  ImuCalibration imu;
  std::optional<TagMap> tag_map;
  Trajectory ground_truth;  // IMU frame in the world, empty when unknown
  // Where each came from, for the resolved config.
  std::string camchain_source, imu_source, tag_map_source;
  // Injected faults (sim/fault_injection.hpp): the plan and where it came
  // from, and the stream that applies them (inside `stream`) for its counts.
  FaultPlan faults;
  std::string faults_source;
  const FaultInjectingStream* fault_stream = nullptr;
  std::optional<TagMap> true_tags;  // where the tags are, when known (the simulator)
};

RunInput open_run_input(const RunInputOptions& options);
// "calibration: cameras from X, IMU from Y": what a run prints before it starts.
std::string calibration_line(const RunInput& input);

class ArgParser;
// The options shared by the commands that read a flight: --camchain, --imu,
// --duration, --start, --faults, --set (pipeline overrides) and --sim-set
// (simulator overrides).
void add_run_input_arguments(ArgParser& args);
// RunInputOptions from those (data and tag map are the caller's).
RunInputOptions run_input_options(const ArgParser& args, const ConfigNode* pipeline);
// --set KEY=VALUE (repeatable), for commands that read a pipeline but no flight.
void add_pipeline_override_argument(ArgParser& args);
// The --set overrides, parsed.
std::vector<ConfigOverride> pipeline_overrides(const ArgParser& args);

}  // namespace fmc
