// The files `fmc-svil run` writes frame by frame (appended to when it
// resumes): trajectory.tum, svio.tum, svio.cov, frames.csv, atm.tum, atm.cov
// and atm.csv. Each line is flushed as it is written: a run killed midway
// (SIGKILL, a power cut of the process) leaves whole lines that fuse and eval
// read.
#pragma once

#include <fstream>
#include <string>

#include "apps/svio_log.hpp"
#include "core/trajectory_io.hpp"
#include "graph/fmc_svil_pipeline.hpp"

namespace fmc {

class RunOutputs {
 public:
  // Opens (creates, or with `resuming` appends to) every file in `out`; throws
  // naming the file that cannot be.
  RunOutputs(const std::string& out, bool resuming);
  TumWriter world;  // the online world-frame trajectory

  // One frame's ATM verdict (atm.csv) and, when accepted, its fix (atm.tum;
  // atm.cov when the estimator gives a covariance: the joint one).
  void write(const AtmMeasurement& m, const PipelineOutput& result);
  // One SVIO frame: its pose (svio.tum), the motion's covariance (svio.cov)
  // and its line of frames.csv.
  void write(const SvioEstimate& e);
  // An Error naming the file when a write failed.
  void finish();

 private:
  std::string out_;
  TumWriter svio_, atm_;
  std::ofstream svio_cov_, atm_cov_;
  SvioFrameLog frame_log_;
  std::ofstream atm_csv_;
};

}  // namespace fmc
