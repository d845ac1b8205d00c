// fmc-svil sweep: many variants of the same flights (issue 7), run locally N
// at a time or as a Slurm job array, gathered into one results table.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "apps/sweep_runner.hpp"
#include "apps/sweep_spec.hpp"
#include "core/error.hpp"

namespace fmc {
namespace {

int collect_only(int argc, const char* const* argv) {
  ArgParser args("sweep --collect DIR",
                 "Gathers DIR/results.csv from the runs of a sweep folder (after a Slurm array, "
                 "or at any time).");
  args.option("collect", "DIR", "the sweep's output folder", std::nullopt, true);
  if (!args.parse(argc, argv)) return 0;
  const SweepLayout layout{args.get("collect")};
  const int rows = collect_results(layout);
  std::printf("wrote %s (%d runs); plots: scripts/plot_sweep.py %s\n", layout.results_csv().c_str(),
              rows, layout.out.c_str());
  return 0;
}

}  // namespace

int run_sweep(int argc, const char* const* argv) {
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--collect") == 0 || std::strncmp(argv[i], "--collect=", 10) == 0)
      return collect_only(argc, argv);
  }
  ArgParser args(
      "sweep SWEEP",
      "Runs a base pipeline on several flights with config values varied over a grid and/or\n"
      "named variants (see experiments/*/sweep.yaml). Each run is one 'fmc-svil run' in\n"
      "DIR/runs/<id>/ with its resolved config, log and status; a finished run is not redone,\n"
      "a failed one is recorded and the sweep goes on. DIR/results.csv has one row per run:\n"
      "the varied values and the metrics. Plots: scripts/plot_sweep.py DIR.\n"
      "Also: 'fmc-svil sweep --collect DIR' rebuilds results.csv (e.g. after --slurm).");
  args.positional("SWEEP", "sweep YAML (pipeline, set, sim_set, flights, grid, variants, slurm)");
  args.option("out", "DIR", "output folder (created; rerun with the same to resume)", std::nullopt,
              true);
  args.option("jobs", "N", "runs at a time locally; with --slurm the array's limit (0: none)", "1");
  args.flag("slurm", "submit a Slurm job array (sbatch --array), one task per missing run");
  args.option("seeds", "RANGE", "replace the grid's seed values, e.g. 1..3 or 1,4,7");
  args.option("duration", "S", "simulate only the first S seconds of every simulated flight");
  args.option("run", "ID", "run only this run (what each Slurm task does)");
  args.flag("list", "print the runs and their state, run nothing");
  args.flag("quiet", "no progress output");
  args.epilog(
      "Exit status: 0 when every run is done, 1 when some failed, 130 when interrupted\n"
      "(Ctrl-C or SIGTERM: running runs are stopped and keep what they wrote).");
  if (!args.parse(argc, argv)) return 0;
  const int jobs = args.get_int("jobs");
  if (jobs < 0 || (jobs == 0 && !args.flag_set("slurm")))
    throw UsageError("--jobs must be at least 1 (0 only with --slurm)");

  SweepSpec spec = read_sweep_spec(args.get("SWEEP"));
  if (const auto seeds = args.find("seeds")) {
    const auto axis = std::find_if(spec.axes.begin(), spec.axes.end(),
                                   [](const SweepAxis& a) { return a.key == "seed"; });
    if (axis == spec.axes.end()) throw UsageError("--seeds: " + spec.file + " has no seed axis");
    axis->values.clear();
    std::stringstream list(*seeds);
    for (std::string item; std::getline(list, item, ',');)
      for (const std::string& v : expand_range(item)) axis->values.push_back(v);
    if (axis->values.empty()) throw UsageError("--seeds: no values in '" + *seeds + "'");
  }
  if (args.find("duration")) {
    const double duration = args.get_double("duration");
    if (!(duration > 0.0)) throw UsageError("--duration must be positive");
    for (SweepFlight& f : spec.flights)
      if (f.simulated) f.duration_s = duration;
  }
  const std::vector<SweepRun> runs = spec.runs();
  const SweepLayout layout{args.get("out")};
  std::filesystem::create_directories(layout.out);
  // Resuming must not mix in runs made with other settings (a finished run is
  // not redone, so they would stand in the results as this sweep's).
  if (!args.find("run")) {
    const std::vector<std::string> changed = changed_runs(spec, runs, layout);
    if (!changed.empty()) {
      throw Error(args.get("SWEEP") + ": " + std::to_string(changed.size()) + " finished run" +
                  (changed.size() > 1 ? "s" : "") + " in " + layout.out +
                  " had other settings than this sweep gives them, first " + changed.front() +
                  "; use another --out, or delete those runs/<id> folders to redo them");
    }
  }
  // A Slurm task (--run) finds the index its submitter wrote; its siblings run at once.
  if (!args.find("run") || !std::filesystem::exists(layout.index_csv()))
    write_run_index(spec, runs, layout);

  if (const auto id = args.find("run")) {
    for (const SweepRun& run : runs) {
      if (run.id != *id) continue;
      const RunStatus status = run_one(spec, run, layout);
      return status == RunStatus::kDone ? 0 : status == RunStatus::kInterrupted ? 130 : 1;
    }
    throw UsageError("no run '" + *id + "' in " + spec.file + " (see --list)");
  }
  if (args.flag_set("list")) {
    for (const SweepRun& run : runs) {
      const RunStatus s = read_run_status(layout, run.id);
      std::printf("%-12s %s\n", s == RunStatus::kMissing ? "to run" : to_string(s), run.id.c_str());
    }
    return 0;
  }
  if (args.flag_set("slurm")) {
    const std::string job = submit_slurm_array(spec, runs, layout, jobs);
    if (job.empty()) {
      std::printf("sweep: all %zu runs are done; nothing submitted\n", runs.size());
      collect_results(layout);
    } else {
      std::printf("sweep: submitted Slurm job array %s (%s/slurm/sweep.sbatch)\n", job.c_str(),
                  layout.out.c_str());
      std::printf("when it has finished: fmc-svil sweep --collect %s\n", layout.out.c_str());
    }
    return 0;
  }

  const LocalSweepResult result =
      run_sweep_locally(spec, runs, layout, jobs, args.flag_set("quiet"));
  const int rows = collect_results(layout);
  std::printf("sweep: %d done now, %d done before, %d failed%s; wrote %s (%d rows)\n", result.done,
              result.skipped, result.failed,
              result.interrupted ? ", interrupted (rerun to finish)" : "",
              layout.results_csv().c_str(), rows);
  if (result.interrupted) return 130;
  return result.failed > 0 ? 1 : 0;
}

}  // namespace fmc
