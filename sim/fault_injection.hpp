// Faults injected into a run's input (issue 35): what goes wrong on a real
// flight, applied to a simulated stream (the simulator config's `faults:`)
// or to a recorded one (`fmc-svil run --faults FILE`), each from a start, for
// a duration, with a strength, every random draw from the plan's seed.
//
//   sensor stream   frame_drops, duplicate_frames, out_of_order_frames,
//                   blackout, exposure, motion_blur, bundle_occlusion,
//                   imu_gap, imu_spikes, imu_saturation, time_offset,
//                   time_jitter
//   tag map         unmapped_tag, wrong_tag_id, moved_bundle,
//                   installation_error
//
// The tag faults change the map the pipeline is given, not the world: the
// pipeline sees only the difference between the two, so a bundle moved by d
// in the world is the map's bundle moved by -d, a tag printed with an id the
// map lacks is the map without that id, and a tag printed with the id of
// another tag is the map placing the first tag where the other is.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.hpp"
#include "core/config.hpp"
#include "core/pose.hpp"
#include "core/tag_map.hpp"
#include "frontends/sensor_stream.hpp"

namespace fmc {

enum class FaultType {
  kFrameDrops,         // probability: each frame in the window lost (1: a burst)
  kDuplicateFrames,    // probability: a frame delivered twice, same stamp
  kOutOfOrderFrames,   // probability: a frame delivered after the next one
  kBlackout,           // every frame black
  kExposure,           // gain: pixel values times gain, saturated
  kMotionBlur,         // length_px: a horizontal box blur of that length
  kBundleOcclusion,    // bundle: its left half covered (needs ground truth)
  kImuGap,             // no IMU samples
  kImuSpikes,          // probability, accel_mps2, gyro_radps: a sample off by that much
  kImuSaturation,      // accel_mps2, gyro_radps: each axis clipped at +-that
  kTimeOffset,         // offset_s: camera stamps later by that (camera-IMU offset)
  kTimeJitter,         // sigma_s: camera stamps jittered (normal, cut at 3 sigma)
  kUnmappedTag,        // tag: the id is not in the map
  kWrongTagId,         // tag, as: tag `tag` reads as tag `as` (mapped elsewhere)
  kMovedBundle,        // bundle, offset_m: the bundle in the world moved by offset_m
  kInstallationError,  // sigma_m, sigma_rad: every bundle off its mapped pose
};

const char* to_string(FaultType type);
bool is_map_fault(FaultType type);

struct Fault {
  FaultType type = FaultType::kFrameDrops;
  double start_s = 0.0, duration_s = 0.0;  // from the stream's first event (stream faults)
  double probability = 1.0;
  double gain = 1.0;
  double length_px = 0.0;
  double accel_mps2 = 0.0, gyro_radps = 0.0;
  double offset_s = 0.0, sigma_s = 0.0;
  int tag = -1, as_tag = -1;
  std::string bundle;
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();
  double sigma_m = 0.0, sigma_rad = 0.0;
  std::string where;  // "FILE: faults[2]", for messages
};

struct FaultPlan {
  std::vector<Fault> faults;
  unsigned long long seed = 1;
  bool empty() const { return faults.empty(); }
  bool has_stream_faults() const;
};

// The `faults:` list (each entry a map with `type` and that type's keys).
FaultPlan read_fault_plan(const ConfigNode& list, unsigned long long seed);
// A file with `faults:` and an optional `seed:`; without one, the draws
// take `default_seed` (a run's: the pipeline's `seed`, so that a sweep's seed
// axis varies the faults too).
FaultPlan read_fault_plan_file(const std::string& path, unsigned long long default_seed = 1);
// One line per fault, for the run's log and metrics.json.
std::string describe(const Fault& fault);

// What the faults did, for metrics.json: the injected truth beside what the
// pipeline noticed.
struct FaultCounts {
  long frames_dropped = 0, frames_duplicated = 0, frames_reordered = 0, frames_altered = 0,
       frames_occluded = 0, frames_retimed = 0;
  long imu_dropped = 0, imu_spiked = 0, imu_clipped = 0;
};

// What bundle_occlusion needs to find a bundle in the images: the rig, the
// IMU's pose in the world over the flight and the tags where they are.
struct FaultScene {
  CameraChain cameras;
  Trajectory T_world_imu;  // empty when unknown
  std::optional<TagMap> world_tags;
};

class FaultInjectingStream final : public SensorStream {
 public:
  // Throws InputError (naming the fault) when a fault needs what `scene` lacks.
  FaultInjectingStream(std::unique_ptr<SensorStream> inner, FaultPlan plan, FaultScene scene);
  ~FaultInjectingStream() override;
  std::optional<SensorEvent> next() override;
  std::size_t stereo_frames() const override;
  std::string name() const override;
  const FaultCounts& counts() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// The map the pipeline is given under the plan's tag faults. Throws InputError
// naming the fault when its tag or bundle is not in `map`.
TagMap apply_map_faults(const TagMap& map, const FaultPlan& plan);

}  // namespace fmc
