// Running a sweep's runs: locally, N at a time, each an `fmc-svil run`
// process; or as a Slurm job array with one task per missing run. Every run
// lives in OUT/runs/<id>/ (the run's outputs, run.log, command.txt, status);
// OUT/results.csv gathers one row per run from those folders, so it can be
// rebuilt at any time (`fmc-svil sweep --collect OUT`).
#pragma once

#include <string>
#include <vector>

#include "apps/sweep_spec.hpp"

namespace fmc {

// What a run's status file says.
enum class RunStatus { kMissing, kDone, kFailed, kInterrupted };
// "missing", "done", "failed" or "interrupted" (results.csv's status column).
const char* to_string(RunStatus status);

struct SweepLayout {
  std::string out;
  std::string run_dir(const std::string& id) const { return out + "/runs/" + id; }
  std::string index_csv() const { return out + "/runs.csv"; }  // the runs and their axis values
  std::string results_csv() const { return out + "/results.csv"; }
};

// The arguments of the run's `fmc-svil run` (without the program).
std::vector<std::string> run_arguments(const SweepSpec& spec, const SweepRun& run,
                                       const SweepLayout& layout);

RunStatus read_run_status(const SweepLayout& layout, const std::string& id);

// The finished runs in OUT whose recorded arguments (runs/<id>/arguments.txt)
// differ from what this sweep gives them now, e.g. quick 60 s runs in the
// folder of a full study: each "ID (ran with 'X' where this sweep gives 'Y')".
std::vector<std::string> changed_runs(const SweepSpec& spec, const std::vector<SweepRun>& runs,
                                      const SweepLayout& layout);

// Writes OUT/runs.csv (id, flight, variant, each axis) so --collect needs only OUT.
void write_run_index(const SweepSpec& spec, const std::vector<SweepRun>& runs,
                     const SweepLayout& layout);

struct LocalSweepResult {
  int done = 0, skipped = 0, failed = 0;
  bool interrupted = false;
};

// Runs every run not yet done, `jobs` at a time; a failed run is recorded and
// the others go on. SIGINT/SIGTERM stop launching runs, pass SIGINT to the
// running ones (they write what they have) and return.
LocalSweepResult run_sweep_locally(const SweepSpec& spec, const std::vector<SweepRun>& runs,
                                   const SweepLayout& layout, int jobs, bool quiet);

// Runs one run in this process's child and records its status (a Slurm task).
RunStatus run_one(const SweepSpec& spec, const SweepRun& run, const SweepLayout& layout);

// Writes OUT/slurm/sweep.sbatch (an array over the runs not yet done, at most
// `max_parallel` at once when > 0) and submits it with sbatch; returns the job
// id, or "" when every run is done.
std::string submit_slurm_array(const SweepSpec& spec, const std::vector<SweepRun>& runs,
                               const SweepLayout& layout, int max_parallel);

// Gathers OUT/results.csv from OUT/runs.csv and each run's folder; returns
// the number of rows.
int collect_results(const SweepLayout& layout);

}  // namespace fmc
