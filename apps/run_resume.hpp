// `fmc-svil run --resume DIR`: what a stopped or killed run left in DIR, cut
// back to the last frame that every per-frame file holds whole and read back,
// so that the run goes on from there (FmcSvilPipeline::resume).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "graph/fusion/stream_fusion.hpp"
#include "graph/svio/svio_odometry.hpp"

namespace fmc {

struct RunResumePoint {
  NavigationState state;  // SVIO's at the last complete frame (t: its IMU time)
  // SVIO's at the frame the resumed window starts from, up to warmup_s
  // before `state` (after the last restart or rebuild), so that by state.t
  // it holds keyframes and tracked landmarks as the stopped one did.
  NavigationState warm_start;
  // svio.tum (+ svio.cov) and atm.tum (+ atm.cov) up to state.t, and the
  // restarts frames.csv records, for the global graph.
  LoggedStreams logged;
  Trajectory online;                 // trajectory.tum up to state.t
  std::vector<SvioEstimate> frames;  // frames.csv's health per frame (t, verdict, restart, rebuild)
  std::map<std::string, long> atm_verdicts;  // atm.csv up to state.t
  long atm_frames = 0;
};

// The IMU stamp of the last frame that svio.tum, svio.cov and frames.csv in
// DIR all hold as whole lines (read only); an InputError naming the file
// when one is missing or holds none.
TimeNs resume_stamp(const std::string& dir);

// Reads DIR's per-frame outputs (svio.tum, svio.cov, frames.csv, trajectory.tum,
// atm.tum, atm.cov, atm.csv), cuts each back to its lines at or before the
// last frame that svio.tum, svio.cov and frames.csv all hold whole (a line a
// kill cut short goes too) and reads what is kept. An InputError naming the
// file when one is missing or no frame is complete.
RunResumePoint cut_back_for_resume(const std::string& dir, double warmup_s);

// Whether two config.resolved.yaml texts are of the same run: every value
// the same but the revision and the command line. Empty when they are; else
// the first top-level key that differs.
std::string resolved_config_difference(const std::string& logged, const std::string& now);

}  // namespace fmc
