// The laboratory experiment of the paper's Sec. 4.1 (Table 2, Figs. 7-9) on
// rendered images: a static stereo camera at distances and angles from the
// single tag (Case 1) or the 2x2 bundle (Cases 2-4), each station held for
// hold_s at the camera rate with fresh sensor noise every frame.
#pragma once

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "graph/tags/atm_estimator.hpp"
#include "sim/bridge_renderer.hpp"
#include "sim/lab_scene.hpp"

namespace fmc {

struct LabConfig {
  CameraChain cameras;
  double rate_hz = 30.0;
  std::vector<double> distances_m = {1, 2, 3, 4, 5};
  std::vector<double> angles_deg = {0, 10, 20, 30, 40, 50, 60};
  double hold_s = 10.0;
  std::vector<AtmCase> cases = {AtmCase::kSingleTag, AtmCase::kBundleMono, AtmCase::kBundleStereo,
                                AtmCase::kJoint};
  LabSceneConfig scene;
  RenderSettings render;
  AtmSettings atm;
  unsigned long long seed = 1;
  int threads = 2;  // stations measured in parallel
  // The summary counts a station for a case only when at least this fraction
  // of its frames gave an accepted measurement (a "10 s mean" of one frame is
  // no mean); the CSV lists every station.
  double min_frames_fraction = 0.1;
};

LabConfig read_lab_config(const ConfigNode& root);

// One case at one station. Errors are of the hold's mean position against the
// truth in the lab frame (x along the wall, y away from it); std is the
// per-frame spread; ae_mean is the mean over frames of (|e_x| + |e_y|) / 2
// (the statistic of Fig. 9).
struct LabResult {
  AtmCase estimator = AtmCase::kBundleStereo;
  double distance_m = 0, angle_deg = 0;
  // NaN (written as empty CSV fields) where no frame was used: such a station
  // has no error, and a 0 would read as a perfect one.
  double err_x_m = NAN, err_y_m = NAN, std_x_m = NAN, std_y_m = NAN, ae_mean_m = NAN;
  int frames_used = 0, frames = 0;
};

using LabProgress = std::function<void(std::size_t done, std::size_t total)>;

std::vector<LabResult> run_lab_experiment(const LabConfig& config, const LabProgress& progress);

void write_lab_results_csv(const std::string& path, const std::vector<LabResult>& results);
// Reads what write_lab_results_csv wrote; bad lines name the file and line.
std::vector<LabResult> read_lab_results_csv(const std::string& path);

// Per-case figures and the paper's qualitative claims checked on them, as
// JSON; `table` gets a printable summary.
std::string lab_summary_json(const LabConfig& config, const std::vector<LabResult>& results,
                             std::string* table);

}  // namespace fmc
