#include "graph/fmc_svil_pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <future>

#include "core/error.hpp"

namespace fmc {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

const std::vector<std::string>& pipeline_sections() {
  static const std::vector<std::string> sections = {"sensors", "tag_map", "svio", "atm",
                                                    "fusion",  "plugins", "seed"};
  return sections;
}

std::vector<std::string> external_measurement_sources(const ConfigNode& pipeline) {
  std::string odometry = "svio";
  std::vector<ConfigNode> lists;
  if (const auto fusion = pipeline.find("fusion"); fusion && fusion->is_map()) {
    if (const auto o = fusion->find("odometry_source")) odometry = o->as<std::string>();
    if (const auto f = fusion->find("factors")) lists.push_back(*f);
  }
  if (const auto svio = pipeline.find("svio"); svio && svio->is_map())
    if (const auto window = svio->find("window"); window && window->is_map())
      if (const auto f = window->find("factors")) lists.push_back(*f);
  std::vector<std::string> sources;
  for (const ConfigNode& list : lists) {
    for (const ConfigNode& entry : list.elements()) {
      if (!entry.is_map()) continue;  // the graphs' own parsers say what is wrong
      const auto source = entry.find("source");
      if (!source) continue;
      const std::string name = source->as<std::string>();
      if (name.empty() || name == odometry || name == "atm") continue;
      if (std::find(sources.begin(), sources.end(), name) == sources.end()) sources.push_back(name);
    }
  }
  return sources;
}

FmcSvilPipeline::FmcSvilPipeline(const ConfigNode& pipeline, const CameraChain& cameras,
                                 const ImuCalibration& imu, std::optional<TagMap> tag_map,
                                 const Registries& registries) {
  pipeline.expect_keys(pipeline_sections());
  // `svio:` with nothing under it (an indentation slip, or `svio: null` as
  // `atm: null` switches the ATM off) would run SVIO on built-in defaults
  // that config.resolved.yaml cannot show.
  if (pipeline.yaml()["svio"] && pipeline.yaml()["svio"].IsNull())
    pipeline.fail(
        "section 'svio' is empty (null): SVIO cannot be switched off; remove the key to keep "
        "the extended file's, or give its keys");
  if (cameras.cameras.size() < 2)
    throw InputError("the camchain must hold two cameras (cam0 left, cam1 right)");
  const auto seed = static_cast<unsigned long long>(pipeline.get_or("seed", 1));
  const SvioSettings svio = pipeline.has("svio")
                                ? read_svio_settings(pipeline["svio"], registries, seed)
                                : SvioSettings{};
  svio_ = std::make_unique<SvioOdometry>(svio, cameras, imu, registries);
  timeshift_ns_ = static_cast<TimeNs>(std::llround(cameras.cameras[0].timeshift_cam_imu_s * 1e9));

  const bool has_atm = pipeline.has("atm"), has_fusion = pipeline.has("fusion");
  if (has_atm != has_fusion) {
    (has_atm ? pipeline["atm"] : pipeline["fusion"])
        .fail(has_atm ? "an atm section needs a fusion section to use its fixes"
                      : "a fusion section needs an atm section for its fixes");
  }
  tight_ = svio_->takes_source("atm");
  if (tight_ && !has_atm)
    pipeline["svio"]["window"]["factors"].fail(
        "a factor takes source 'atm' (tags inside the window): the pipeline needs an atm "
        "section");
  if (!has_atm) return;
  if (!tag_map)
    pipeline["atm"].fail("no tag map: give one (--tag-map, or tag_map: in the pipeline)");
  AtmSettings atm = read_atm_settings(pipeline["atm"]);
  if (const auto corner = pipeline["atm"].find("corner_factor"))
    atm.joint.corner_factor = corner_factor_type(registries, *corner);
  if (const auto photometric = pipeline["atm"].find("photometric")) {
    if (const auto factor = photometric->find("factor"))
      atm.photometric.pixel_factor = photometric_factor_type(registries, *factor);
  }
  tag_search_ = std::make_unique<TagSearchPlanner>(atm.search, cameras, *tag_map);
  atm_ = std::make_unique<AtmEstimator>(atm, cameras, std::move(*tag_map));
  fusion_ = std::make_unique<GlobalPoseGraph>(pipeline["fusion"], registries);
  if (!fusion_->consumes("atm"))
    pipeline["fusion"]["factors"].fail("no factor takes source 'atm' (the ATM's fixes)");
}

FmcSvilPipeline::~FmcSvilPipeline() = default;

void FmcSvilPipeline::take_atm(AtmMeasurement m, double frame_stage_s, PipelineOutput* out) {
  out->atm = std::move(m);
  const AtmMeasurement& fix = *out->atm;
  ++atm_frames_;
  timing_.frame_stage_s += frame_stage_s;
  if (!fix.accepted()) return;
  ++atm_accepted_;
  tag_search_->on_fix();
  const auto start = std::chrono::steady_clock::now();
  const std::vector<double> values = atm_fix_values(fix);
  if (fix.has_covariance) {
    const Eigen::MatrixXd covariance = atm_fix_covariance(fix);
    fusion_->add_measurement("atm", fix.t, values, &covariance);
  } else {
    fusion_->add_measurement("atm", fix.t, values);
  }
  timing_.fusion_s += seconds_since(start);
  if (!tight_) return;
  // Tags inside the window: the first fix places IR in the world (the
  // window refines it from the corners); every fix's corners are readings of
  // source `atm` at the frame's stamp, which the frame's keyframe takes.
  const std::optional<NavigationState>& now = svio_->imu_rate_state();
  if (!svio_->world_anchor() && now) {
    svio_->set_world_anchor(fix.T_world_body * now->T_IR_imu.inverse());
    std::fprintf(stderr, "fmc-svil: IR placed in the world at %.3f s by the first tag fix (%s)\n",
                 1e-9 * static_cast<double>(fix.t), fix.bundle.c_str());
  }
  if (!svio_->world_anchor()) return;
  SensorEvent corner;
  corner.kind = SensorEvent::Kind::kMeasurement;
  corner.measurement.source = "atm";
  corner.measurement.t = fix.t;
  for (const BundleTagMeasurement& c : fix.corners) {
    corner.measurement.values = c.encode();
    svio_->process(corner);
  }
}

PipelineOutput FmcSvilPipeline::process(const SensorEvent& event) {
  PipelineOutput out;
  if (event.kind == SensorEvent::Kind::kMeasurement) {
    // Another sensor's reading: to the window and the fusion, as their
    // factors name its source.
    svio_->process(event);
    const SourceMeasurement& m = event.measurement;
    if (fusion_ && fusion_->consumes(m.source)) fusion_->add_measurement(m.source, m.t, m.values);
    return out;
  }
  if (event.kind == SensorEvent::Kind::kStereo && !svio_->takes_frame(event.stereo.t)) {
    svio_->process(event);  // skipped and counted there: not after the previous frame
    return out;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::future<AtmMeasurement> atm;
  TagSearch search;
  if (atm_ && event.kind == SensorEvent::Kind::kStereo) {
    // Predicted from the last frame's world pose, a frame period ago, carried
    // to this frame by SVIO's IMU propagation (up to its last IMU sample).
    const double dt_s =
        last_stereo_t_ ? 1e-9 * static_cast<double>(event.stereo.t - *last_stereo_t_) : 0.0;
    last_stereo_t_ = event.stereo.t;
    const std::optional<NavigationState>& now = svio_->imu_rate_state();
    if (now && T_IR_at_world_pose_) {
      const TimeNs t_imu = event.stereo.t + timeshift_ns_;
      search = tag_search_->next(dt_s, T_IR_at_world_pose_->inverse() * now->T_IR_imu,
                                 1e-9 * static_cast<double>(std::llabs(t_imu - now->t)));
    } else {
      search = tag_search_->next(dt_s);
    }
    // The detectors only read the frame, which outlives the future.
    out.atm_search = search.full_frame ? "full" : search.empty() ? "none" : "regions";
    atm = std::async(std::launch::async, [this, &event, &search, &out] {
      const auto start = std::chrono::steady_clock::now();
      AtmMeasurement m = atm_->process(event.stereo, &search);
      m.t = event.stereo.t + timeshift_ns_;
      const double seconds = seconds_since(start);
      timing_.atm_s += seconds;
      out.atm_ms = 1e3 * seconds;
      return m;
    });
  }
  // Tags inside the window: the frame's corners reach the window before the
  // frame does (the ATM then does not run beside the frontend).
  // A frame the run had measured before it stopped gives no ATM result again.
  const bool logged_frame = resumed_t_ && event.kind == SensorEvent::Kind::kStereo &&
                            event.stereo.t + timeshift_ns_ <= *resumed_t_;
  if (tight_ && atm.valid() && !logged_frame) take_atm(atm.get(), seconds_since(t0), &out);
  out.odometry = svio_->process(event);
  if (resumed_t_) {
    const TimeNs logged = *resumed_t_;
    out.odometry.erase(std::remove_if(out.odometry.begin(), out.odometry.end(),
                                      [logged](const SvioEstimate& e) { return e.t <= logged; }),
                       out.odometry.end());
  }
  if (atm.valid() && logged_frame) {
    atm.get();
  } else if (atm.valid()) {
    take_atm(atm.get(), seconds_since(t0), &out);
  }
  for (const SvioEstimate& e : out.odometry) {
    timing_.frontend_s += e.frontend_s;
    timing_.backend_s += e.backend_s;
    if (!fusion_) continue;
    const auto start = std::chrono::steady_clock::now();
    const Eigen::MatrixXd covariance = e.relative_covariance;
    fusion_->add_odometry(e.t, e.state.T_IR_imu, &covariance, e.reinitialized);
    if (e.reinitialized) tag_search_->on_restart();
    // No world pose before the first fix has placed IR in the world: the
    // window's own (tags inside it) or the global graph's online one.
    if (tight_ ? e.T_world_IR.has_value() : fusion_->stats().solves > 0) {
      out.world.push_back(tight_ ? StampedPose{e.t, *e.T_world_IR * e.state.T_IR_imu}
                                 : fusion_->online_trajectory().back());
      tag_search_->observe_pose(out.world.back().pose, e.state.v_IR.norm());
      T_IR_at_world_pose_ = e.state.T_IR_imu;
    }
    timing_.fusion_s += seconds_since(start);
  }
  out.event_ms = 1e3 * seconds_since(t0);
  return out;
}

void FmcSvilPipeline::resume(const LoggedStreams& logged, TimeNs logged_until,
                             const NavigationState& start, double speed_m_s, long atm_frames) {
  svio_->resume_at(start);
  resumed_t_ = logged_until;
  if (!fusion_) return;
  feed_streams(*fusion_, logged);
  atm_frames_ = atm_frames;
  atm_accepted_ = static_cast<long>(logged.fixes.size());
  if (fusion_->stats().solves == 0 || logged.odometry.empty()) return;
  // The tag search as it stood, replayed as process() drives it: sure of
  // the pose from the last fix on (unless SVIO restarted since), its drift
  // grown by the path flown since.
  std::size_t next_fix = 0;
  for (const StampedPose& pose : fusion_->online_trajectory()) {
    for (; next_fix < logged.fixes.size() && logged.fixes[next_fix].t <= pose.t; ++next_fix)
      tag_search_->on_fix();
    if (logged.restarts.count(pose.t) > 0) tag_search_->on_restart();
    tag_search_->observe_pose(pose.pose, speed_m_s);
  }
  if (next_fix < logged.fixes.size()) tag_search_->on_fix();
  T_IR_at_world_pose_ = logged.odometry.back().pose;
}

void FmcSvilPipeline::finish() {
  if (!fusion_) return;
  const auto start = std::chrono::steady_clock::now();
  fusion_->finish();
  timing_.fusion_s += seconds_since(start);
}

}  // namespace fmc
