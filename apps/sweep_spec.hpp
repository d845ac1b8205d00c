// A sweep: one base pipeline run on several flights with config values
// varied over a grid and/or a list of named variants (issue 7). Each run is
// one `fmc-svil run` with --set/--sim-set overrides; its id names what it
// varies (zigzag_value=0.9_seed=3), so a rerun finds the runs already done.
//
//   pipeline: ../../configs/pipelines/fmc_svil.yaml
//   set: {svio.window.max_solver_time_s: 1}   # every run (variants may set it again)
//   sim_set: {render.glare: 0}                # every simulated flight
//   flights:
//     - {name: zigzag, data: ../../configs/sim/zigzag_sunny.yaml, duration: 60}
//     - {name: recorded, data: /flights/pier3.bag}
//     - {name: logged, odom: stage1/runs/zz_seed={seed}/svio.tum,   # fusion only
//        fixes: stage1/runs/zz_seed={seed}/atm.tum, gt: stage1/runs/zz_seed={seed}/groundtruth.tum,
//        odom_cov: .../svio.cov, fixes_cov: .../atm.cov}                 # optional
//   grid:                                 # every combination
//     fusion.factors[absolute_pose].weight.value: [0.5, 0.7, 0.9, 0.99]
//     seed: 1..10                         # pipeline and simulator seed
//     sim.render.lighting: [sunny, cloudy]  # sim.* keys go to the simulator
//   variants:                             # crossed with the grid
//     - {name: paper}
//     - {name: covariance, set: {fusion.factors[absolute_pose].weight: {policy: covariance}}}
//     - {name: bursts, faults: faults/bursts.yaml}   # run --faults (sim/fault_injection.hpp)
//   slurm: {partition: batch, time: "01:00:00", cpus_per_task: 2, mem: 4G}
#pragma once

#include <string>
#include <vector>

#include "core/config.hpp"

namespace fmc {

// A flight is data for `fmc-svil run` (EuRoC folder, ROS1 bag, simulator
// YAML) or logged streams for `fmc-svil fuse` (odometry, fixes, ground truth:
// the fusion module alone, seconds per run). Paths are absolute; in logged
// paths `{seed}` stands for the run's seed.
struct SweepFlight {
  std::string name;
  std::string data;
  bool simulated = false;
  double duration_s = 0.0;          // simulator only; 0: the whole flight
  std::string odom, fixes, gt;      // logged streams (data empty)
  std::string odom_cov, fixes_cov;  // their covariance sidecars (optional)
  bool logged() const { return data.empty(); }
};

struct SweepAxis {
  std::string key;                  // as written: a pipeline key path, `seed`, or sim.<key>
  std::string label;                // short name used in run ids
  std::vector<std::string> values;  // YAML text of each value
};

struct SweepVariant {
  std::string name;
  std::vector<ConfigOverride> pipeline, simulator;
  std::string faults;  // a run --faults file (absolute), or empty
};

struct SweepRun {
  std::string id;
  SweepFlight flight;
  std::string variant;                   // empty when the sweep has no variants
  std::vector<std::string> axis_values;  // one per axis, YAML text
  std::vector<ConfigOverride> pipeline_overrides, simulator_overrides;
  std::string faults;  // the variant's --faults file, or empty
};

struct SlurmSettings {
  std::string partition, time, mem;
  int cpus_per_task = 2;
  std::vector<std::string> extra;  // further #SBATCH lines, e.g. --qos=normal
};

struct SweepSpec {
  std::string file;      // the sweep YAML
  std::string pipeline;  // absolute
  // Overrides of every run, before its variant's and the grid's.
  std::vector<ConfigOverride> pipeline_set, simulator_set;
  std::vector<SweepFlight> flights;
  std::vector<SweepAxis> axes;
  std::vector<SweepVariant> variants;
  SlurmSettings slurm;

  // Flights x variants x grid, in that nesting order; ids are unique.
  std::vector<SweepRun> runs() const;
};

// Reads and checks a sweep file; errors name the file, line and key.
SweepSpec read_sweep_spec(const std::string& path);

// "1..10" -> 1, 2, ..., 10; anything else -> itself (one value). A range of
// more than 10000 values is an error (a typo, not a study).
std::vector<std::string> expand_range(const std::string& text);

}  // namespace fmc
