#include "apps/svio_log.hpp"

#include <cstdio>
#include <sstream>

#include "core/error.hpp"
#include "core/output_file.hpp"
#include "core/time.hpp"

namespace fmc {

SvioFrameLog::SvioFrameLog(const std::string& path, bool append)
    : path_(path), out_(open_output(path, append)) {
  if (append) return;
  out_ << "t_s,keyframe,features,landmarks_used,reinitialized,frontend_ms,backend_ms,"
          "vx,vy,vz,bax,bay,baz,bgx,bgy,bgz,stereo_matches,lost_in_tracking,lost_to_ransac,"
          "new_features,parallax_px,track_ratio,health,health_reason,velocity_innovation_mps,"
          "velocity_innovation_sigma,window_landmarks,near_landmarks,observations_checked,"
          "observations_rejected,reprojection_chi2,accel_bias_step,gyro_bias_step,"
          "frame_observations_checked,frame_observations_rejected,vision_only_consistent,"
          "camera_frozen,vision_disagreement_m,restart_explains_m,newest_observations_checked,"
          "newest_observations_rejected,rebuilt\n";
}

void SvioFrameLog::write(const SvioEstimate& e) {
  out_ << format_seconds(e.t) << ',' << e.keyframe << ',' << e.features << ',' << e.landmarks_used
       << ',' << e.reinitialized << ',' << 1e3 * e.frontend_s << ',' << 1e3 * e.backend_s;
  for (const Eigen::Vector3d* v : {&e.state.v_IR, &e.state.accel_bias, &e.state.gyro_bias})
    out_ << ',' << v->x() << ',' << v->y() << ',' << v->z();
  const FrameSignals& f = e.signals.frame;
  const SolveSignals w = e.signals.solve.value_or(SolveSignals{});
  out_ << ',' << e.stereo_matches << ',' << e.lost_in_tracking << ',' << e.lost_to_ransac << ','
       << e.new_features << ',' << e.parallax_px << ',' << e.track_ratio << ','
       << to_string(e.health.health) << ",\"" << e.health.reason << "\","
       << f.velocity_innovation_mps << ',' << f.velocity_innovation_sigma << ','
       << w.window_landmarks << ',' << w.near_landmarks << ',' << w.observations.checked << ','
       << w.observations.rejected << ',' << w.reprojection_chi2 << ',' << w.accel_bias_step << ','
       << w.gyro_bias_step << ',' << f.observations.checked << ',' << f.observations.rejected << ','
       << f.vision_only_consistent << ',' << f.camera_frozen << ',' << f.vision_disagreement_m
       << ',' << f.restart_explains_m << ',' << w.newest_observations.checked << ','
       << w.newest_observations.rejected << ',' << e.rebuilt << '\n';
  check_output(out_, path_);  // a line at a time: a killed run leaves whole lines
}

void SvioFrameLog::flush() { check_output(out_, path_); }

void SvioHealthTally::add(const SvioEstimate& e) {
  const SvioHealth h = e.health.health;
  if (last_t_) seconds_[static_cast<int>(h)] += ns_to_seconds(e.t - *last_t_);
  restarts_ += e.reinitialized && !e.rebuilt;
  rebuilds_ += e.rebuilt;
  if (log_ && !e.started.empty())
    std::fprintf(stderr, "svio: %s s: %s\n", format_seconds(e.t).c_str(), e.started.c_str());
  if (h != last_) {
    ++changes_;
    if (log_) {
      std::fprintf(stderr, "svio: %s s: %s -> %s%s%s\n", format_seconds(e.t).c_str(),
                   to_string(last_).c_str(), to_string(h).c_str(),
                   e.health.reason.empty() ? "" : ": ", e.health.reason.c_str());
    }
  }
  last_ = h;
  last_t_ = e.t;
}

std::string SvioHealthTally::json() const {
  std::ostringstream o;
  o << "{\"ok_s\": " << seconds_[0] << ", \"degraded_s\": " << seconds_[1]
    << ", \"diverged_s\": " << seconds_[2] << ", \"restarts\": " << restarts_
    << ", \"rebuilds\": " << rebuilds_ << ", \"changes\": " << changes_ << "}";
  return o.str();
}

}  // namespace fmc
