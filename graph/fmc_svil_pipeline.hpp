// FMC-SVIL end to end (paper Fig. 2): SVIO gives the local pose in IR, the
// ATM gives world-frame fixes whenever a bundle is in view, and the weighted
// global pose graph (Eq. 23-25) fuses them into T_world_body, all driven by
// sensor events in timestamp order as online. On each stereo frame the ATM
// runs in a thread of its own while the SVIO frontend tracks the same frame;
// the fix enters the graph before the frame's odometry (same stamp).
//
// The pipeline's sections decide what runs: `svio` always; `atm` and `fusion`
// together (or neither: SVIO alone, no world frame).
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "core/calibration.hpp"
#include "core/config.hpp"
#include "core/tag_map.hpp"
#include "factors/registries.hpp"
#include "graph/fusion/global_pose_graph.hpp"
#include "graph/fusion/stream_fusion.hpp"
#include "graph/svio/svio_odometry.hpp"
#include "graph/tags/atm_estimator.hpp"
#include "graph/tags/tag_search.hpp"

namespace fmc {

// What one event produced.
struct PipelineOutput {
  std::vector<SvioEstimate> odometry;  // frames SVIO completed (IR frame)
  // Online world pose of each, when fusing, from the first solve on (before
  // it, where IR sits in the world is unknown).
  std::vector<StampedPose> world;
  std::optional<AtmMeasurement> atm;  // this event's frame, any verdict (IMU time)
  const char* atm_search = "";        // ... searched in "full", "regions" or "none"
  double atm_ms = 0.0;                // ... and its detection and estimate, wall time
  double event_ms = 0.0;              // the whole event, wall time
};

struct PipelineTiming {
  double frontend_s = 0.0, backend_s = 0.0, atm_s = 0.0, fusion_s = 0.0;
  // Wall time of the frame stage (ATM and frontend side by side).
  double frame_stage_s = 0.0;
};

class FmcSvilPipeline {
 public:
  // `pipeline` is the whole pipeline YAML; `tag_map` is needed when it has an
  // `atm` section. `registries` must outlive the pipeline.
  FmcSvilPipeline(const ConfigNode& pipeline, const CameraChain& cameras, const ImuCalibration& imu,
                  std::optional<TagMap> tag_map, const Registries& registries);
  ~FmcSvilPipeline();
  FmcSvilPipeline(const FmcSvilPipeline&) = delete;
  FmcSvilPipeline& operator=(const FmcSvilPipeline&) = delete;

  PipelineOutput process(const SensorEvent& event);
  // Continues a run from what it logged (apps/run_resume.hpp), before any
  // event: the global graph takes `logged` (the odometry and fixes up to
  // `logged_until`) in time order as it did online; SVIO starts a fresh
  // window at the frame at start.t (at or before logged_until) from `start`,
  // the IR frame kept; results up to logged_until are not given again.
  // `atm_frames`: the frames the ATM had looked at; `speed_m_s` at the end.
  void resume(const LoggedStreams& logged, TimeNs logged_until, const NavigationState& start,
              double speed_m_s, long atm_frames);
  // Associates what is pending in the graph and runs its last solve.
  void finish();

  bool fusing() const { return fusion_ != nullptr; }
  const SvioOdometry& svio() const { return *svio_; }
  const GlobalPoseGraph* fusion() const { return fusion_.get(); }
  const AtmEstimator* atm() const { return atm_.get(); }
  const PipelineTiming& timing() const { return timing_; }
  // Where the ATM looked (graph/tags/tag_search.hpp); null without an ATM.
  const TagSearchPlanner* tag_search() const { return tag_search_.get(); }
  long atm_frames() const { return atm_frames_; }
  long atm_accepted() const { return atm_accepted_; }

 private:
  // The ATM's result for a frame: counted, its fix to the global graph and,
  // with tags inside the window, its corners to SVIO.
  void take_atm(AtmMeasurement m, double frame_stage_s, PipelineOutput* out);

  std::unique_ptr<SvioOdometry> svio_;
  bool tight_ = false;  // svio.window.factors takes the ATM's corners (source atm)
  std::unique_ptr<AtmEstimator> atm_;
  std::unique_ptr<GlobalPoseGraph> fusion_;
  std::unique_ptr<TagSearchPlanner> tag_search_;
  std::optional<TimeNs> last_stereo_t_;
  std::optional<Pose> T_IR_at_world_pose_;  // SVIO's pose of the tag search's last world pose
  TimeNs timeshift_ns_ = 0;                 // camera stamp + this = IMU time
  PipelineTiming timing_;
  long atm_frames_ = 0, atm_accepted_ = 0;
  std::optional<TimeNs> resumed_t_;  // results up to this stamp were logged before
};

// The sections a pipeline YAML may have.
const std::vector<std::string>& pipeline_sections();

// The other sensors whose readings the pipeline's factors take: the sources
// of svio.window.factors and fusion.factors entries, besides SVIO's odometry
// and the ATM's fixes (which the pipeline makes itself). In order, once each.
std::vector<std::string> external_measurement_sources(const ConfigNode& pipeline);

}  // namespace fmc
