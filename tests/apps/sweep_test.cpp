// fmc-svil sweep: the expansion of a sweep file into runs, and on a tiny
// sweep of short simulated flights: results.csv, a failing run recorded
// without stopping the others, and a killed sweep that a rerun finishes
// without redoing what was done.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "apps/sweep_runner.hpp"
#include "apps/sweep_spec.hpp"
#include "sim/fault_injection.hpp"
#include "tests/support/cli_runner.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/read_file.hpp"

namespace fmc {
namespace {

namespace fs = std::filesystem;
using test::CliResult;
using test::run_cli;

const std::string kSource = FMC_SOURCE_DIR;

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

// A sweep file in `dir` with the given body after the pipeline line.
std::string write_sweep(const std::string& dir, const std::string& body) {
  return test::write_text_file(
      dir + "/sweep.yaml", "pipeline: " + kSource + "/configs/pipelines/fmc_svil.yaml\n" + body);
}

TEST(SweepSpec, GridTimesVariantsOnEveryFlightWithReadableIds) {
  const std::string dir = test::fresh_temp_dir("sweep_spec");
  const std::string file =
      write_sweep(dir, "flights:\n  - {name: zz, data: " + kSource +
                           "/configs/sim/zigzag_sunny.yaml, duration: 30}\n"
                           "grid:\n  fusion.factors[absolute_pose].weight.value: [0.5, 0.9]\n"
                           "  seed: 1..3\n  sim.render.lighting: [sunny]\n"
                           "variants:\n  - {name: paper}\n"
                           "  - name: adaptive\n    set:\n"
                           "      fusion.factors[absolute_pose].weight: {policy: residual}\n");
  const SweepSpec spec = read_sweep_spec(file);
  const std::vector<SweepRun> runs = spec.runs();
  ASSERT_EQ(runs.size(), 2u * 2u * 3u * 1u);
  EXPECT_EQ(runs.front().id, "zz_paper_value=0.5_seed=1_lighting=sunny");
  EXPECT_EQ(runs.back().id, "zz_adaptive_value=0.9_seed=3_lighting=sunny");
  EXPECT_DOUBLE_EQ(runs.front().flight.duration_s, 30.0);
  // seed goes to both the pipeline and the simulator; sim.* to the simulator.
  const SweepRun& last = runs.back();
  ASSERT_EQ(last.pipeline_overrides.size(), 3u);
  EXPECT_EQ(last.pipeline_overrides[0].text(),
            "fusion.factors[absolute_pose].weight={policy: residual}");
  EXPECT_EQ(last.pipeline_overrides[1].text(), "fusion.factors[absolute_pose].weight.value=0.9");
  EXPECT_EQ(last.pipeline_overrides[2].text(), "seed=3");
  ASSERT_EQ(last.simulator_overrides.size(), 2u);
  EXPECT_EQ(last.simulator_overrides[0].text(), "seed=3");
  EXPECT_EQ(last.simulator_overrides[1].text(), "render.lighting=sunny");
  EXPECT_EQ(expand_range("3..5"), (std::vector<std::string>{"3", "4", "5"}));
  EXPECT_EQ(expand_range("a..b"), std::vector<std::string>{"a..b"});
}

// Sweep-wide overrides reach every run ahead of its variant's and the grid's
// (a later one wins), simulator ones only the simulated flights; ids unchanged.
TEST(SweepSpec, SweepWideOverridesComeFirstInEveryRun) {
  const std::string dir = test::fresh_temp_dir("sweep_set");
  const std::string file = write_sweep(
      dir,
      "set: {svio.window.max_solver_time_s: 1, svio.window.keyframes: 8}\n"
      "sim_set: {render.glare: 0}\n"
      "flights:\n  - {name: zz, data: " +
          kSource + "/configs/sim/zigzag_sunny.yaml}\n" + "  - {name: logged, odom: " + kSource +
          "/configs/sim/demo.yaml, fixes: " + kSource +
          "/configs/sim/demo.yaml}\n"
          "grid: {seed: 1..2}\n"
          "variants:\n  - {name: base}\n  - {name: short, set: {svio.window.keyframes: 5}}\n");
  const std::vector<SweepRun> runs = read_sweep_spec(file).runs();
  ASSERT_EQ(runs.size(), 2u * 2u * 2u);
  EXPECT_EQ(runs[2].id, "zz_short_seed=1");
  const auto texts = [](const std::vector<ConfigOverride>& overrides) {
    std::vector<std::string> out;
    for (const ConfigOverride& o : overrides) out.push_back(o.text());
    return out;
  };
  EXPECT_EQ(texts(runs[2].pipeline_overrides),
            (std::vector<std::string>{"svio.window.max_solver_time_s=1", "svio.window.keyframes=8",
                                      "svio.window.keyframes=5", "seed=1"}));
  EXPECT_EQ(texts(runs[2].simulator_overrides),
            (std::vector<std::string>{"render.glare=0", "seed=1"}));
  const SweepRun& logged = runs[4];
  EXPECT_EQ(logged.id, "logged_base_seed=1");
  EXPECT_EQ(texts(logged.pipeline_overrides),
            (std::vector<std::string>{"svio.window.max_solver_time_s=1", "svio.window.keyframes=8",
                                      "seed=1"}));
  EXPECT_TRUE(logged.simulator_overrides.empty());
}

TEST(SweepSpec, BadSweepsNameTheFileAndKey) {
  const std::string dir = test::fresh_temp_dir("sweep_bad");
  const std::string flight =
      "flights:\n  - {name: zz, data: " + kSource + "/configs/sim/zigzag_sunny.yaml}\n";
  const auto error_for = [&](const std::string& body) {
    return test::error_of([&] { read_sweep_spec(write_sweep(dir, body)); });
  };
  EXPECT_NE(error_for(flight + "grd: {seed: [1]}\n").find("did you mean 'grid'"),
            std::string::npos);
  EXPECT_NE(error_for("flights:\n  - {name: x, data: /no/such.yaml}\n").find("no such file"),
            std::string::npos);
  const std::string selector = error_for(flight + "grid:\n  fusion.factors[imu].weight: [1]\n");
  EXPECT_NE(selector.find("no element with type 'imu'"), std::string::npos) << selector;
  EXPECT_NE(selector.find("sweep.yaml"), std::string::npos) << selector;
  // A recorded flight has no simulator to vary.
  const std::string recorded = error_for("flights:\n  - {name: rec, data: " + dir +
                                         "}\ngrid: {sim.render.lighting: [cloudy]}\n");
  EXPECT_NE(recorded.find("'rec' is recorded"), std::string::npos) << recorded;
  EXPECT_NE(error_for(flight + "variants:\n  - {name: a}\n  - {name: a}\n").find("two variants"),
            std::string::npos);
  // A range that is a typo, not a study: refused before anything is expanded.
  const std::string huge = error_for(flight + "grid: {seed: 1..1000000000000}\n");
  EXPECT_NE(huge.find("grid.seed"), std::string::npos) << huge;
  EXPECT_NE(huge.find("more than 10000 values"), std::string::npos) << huge;
  const std::string runs =
      error_for(flight + "grid: {seed: 1..1000, svio.window.keyframes: 1..1000}\n");
  EXPECT_NE(runs.find("more than 100000 runs"), std::string::npos) << runs;
  // Names are folder names of their own: "." or ".." would make a run's
  // folder the runs folder or --out itself, removed when the run starts.
  for (const std::string name : {".", "..", ".hidden", "a/b", ""}) {
    const std::string flight_error =
        error_for("flights:\n  - {name: '" + name + "', data: " + kSource +
                  "/configs/sim/zigzag_sunny.yaml}\n");
    EXPECT_NE(flight_error.find("flights[0].name"), std::string::npos)
        << name << ": " << flight_error;
    EXPECT_NE(flight_error.find("not starting with '.'"), std::string::npos) << flight_error;
    const std::string variant_error = error_for(flight + "variants:\n  - {name: '" + name + "'}\n");
    EXPECT_NE(variant_error.find("variants[0].name"), std::string::npos)
        << name << ": " << variant_error;
  }
}

// A variant's faults file goes to its runs as --faults (absolute); a missing
// file, or faults on logged streams (fuse has no input to fault), is refused.
TEST(SweepSpec, VariantFaultsBecomeTheRunsFaultsOption) {
  const std::string dir = test::fresh_temp_dir("sweep_faults");
  test::write_text_file(
      dir + "/bursts.yaml",
      "faults: [{type: frame_drops, start_s: 1, duration_s: 1, probability: 1}]\n");
  const std::string flight =
      "flights:\n  - {name: zz, data: " + kSource + "/configs/sim/zigzag_sunny.yaml}\n";
  const SweepSpec spec = read_sweep_spec(write_sweep(
      dir, flight + "variants:\n  - {name: clean}\n  - {name: b, faults: bursts.yaml}\n"));
  const std::vector<SweepRun> runs = spec.runs();
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_TRUE(runs[0].faults.empty());
  EXPECT_EQ(runs[1].faults, fs::path(dir + "/bursts.yaml").lexically_normal().string());
  const auto error_for = [&](const std::string& body) {
    return test::error_of([&] { read_sweep_spec(write_sweep(dir, body)); });
  };
  const std::string missing = error_for(flight + "variants:\n  - {name: b, faults: none.yaml}\n");
  EXPECT_NE(missing.find("variants[0].faults"), std::string::npos) << missing;
  EXPECT_NE(missing.find("no such file"), std::string::npos) << missing;
  const std::string logged = error_for("flights:\n  - {name: lg, odom: " + kSource +
                                       "/configs/sim/demo.yaml, fixes: " + kSource +
                                       "/configs/sim/demo.yaml}\n"
                                       "variants:\n  - {name: b, faults: bursts.yaml}\n");
  EXPECT_NE(logged.find("flight lg is logged streams"), std::string::npos) << logged;
}

TEST(SweepSpec, EveryShippedStudyParses) {
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(kSource + "/experiments")) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    // A study's fault plans (run --faults files, named by its variants).
    if (ConfigNode::load_file(entry.path().string()).has("faults")) {
      EXPECT_FALSE(read_fault_plan_file(entry.path().string()).empty());
      continue;
    }
    const SweepSpec spec = read_sweep_spec(entry.path().string());
    EXPECT_FALSE(spec.runs().empty());
    ++files;
  }
  EXPECT_GE(files, 10);
}

// Short flights (1.2 s at rest: the initialisation and the take-off bundle)
// keep each run to a few seconds.
const std::string kTinyFlights =
    "flights:\n  - {name: demo, data: " + kSource + "/configs/sim/demo.yaml, duration: 1.2}\n";

// A folder where a run's would go that the sweep did not write is the
// user's: the sweep stops before starting anything and leaves it as it was.
TEST(Sweep, NeverRemovesAFolderItDidNotWrite) {
  const std::string dir = test::fresh_temp_dir("sweep_theirs");
  const std::string file = write_sweep(dir, kTinyFlights);
  fs::create_directories(dir + "/out/runs/demo");
  const std::string notes = test::write_text_file(dir + "/out/runs/demo/notes.txt", "mine\n");
  const CliResult r = run_cli("sweep " + file + " --out " + dir + "/out --jobs 1");
  EXPECT_NE(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find(dir + "/out/runs/demo: exists and is no sweep run's folder"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(test::read_file(notes), "mine\n");
}

TEST(Sweep, RecordsAFailedRunAndFinishesTheOthers) {
  const std::string dir = test::fresh_temp_dir("sweep_fail");
  const std::string file = write_sweep(
      dir, kTinyFlights +
               "variants:\n  - {name: good}\n  - {name: typo, set: {svio.window.keyframse: 5}}\n");
  const CliResult r = run_cli("sweep " + file + " --out " + dir + "/out --jobs 2");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  const std::vector<std::string> rows = lines_of(test::read_file(dir + "/out/results.csv"));
  ASSERT_EQ(rows.size(), 3u) << r.out;
  EXPECT_EQ(rows[0].rfind("run,flight,variant,status,ape_rmse", 0), 0u) << rows[0];
  EXPECT_EQ(rows[1].rfind("demo_good,demo,good,done,0.", 0), 0u) << rows[1];
  EXPECT_EQ(rows[2].rfind("demo_typo,demo,typo,failed,", 0), 0u) << rows[2];
  EXPECT_NE(rows[2].find("did you mean 'keyframes'"), std::string::npos) << rows[2];
  // Each run keeps the command that reproduces it.
  EXPECT_NE(test::read_file(dir + "/out/runs/demo_typo/command.txt")
                .find("--set svio.window.keyframse=5"),
            std::string::npos);
}

TEST(Sweep, AKilledSweepResumesWithOnlyTheMissingRuns) {
  const std::string dir = test::fresh_temp_dir("sweep_resume");
  const std::string file = write_sweep(dir, kTinyFlights + "grid: {seed: 1..3}\n");
  const std::string out = dir + "/out";
  const std::string first_status = out + "/runs/demo_seed=1/status";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl(FMC_CLI, FMC_CLI, "sweep", file.c_str(), "--out", out.c_str(), "--jobs", "1",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Stop it once the first run is done (SIGTERM, as a scheduler or kill would).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(240);
  while (!fs::exists(first_status) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(fs::exists(first_status)) << "the first run never finished";
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_EQ(test::read_file(first_status), "done\n");
  EXPECT_NE(test::read_file(out + "/runs/demo_seed=3/status"), "done\n");  // not reached yet
  const auto first_time = fs::last_write_time(first_status);

  const CliResult rerun = run_cli("sweep " + file + " --out " + out + " --jobs 1");
  ASSERT_EQ(rerun.exit_code, 0) << rerun.out;
  EXPECT_NE(rerun.out.find("1 already done, 2 to run"), std::string::npos) << rerun.out;
  EXPECT_EQ(fs::last_write_time(first_status), first_time);  // not redone
  const std::vector<std::string> rows = lines_of(test::read_file(out + "/results.csv"));
  ASSERT_EQ(rows.size(), 4u);
  for (std::size_t i = 1; i < rows.size(); ++i)
    EXPECT_NE(rows[i].find(",done,"), std::string::npos) << rows[i];
  // --collect rebuilds the same table from the folder alone.
  const std::string table = test::read_file(out + "/results.csv");
  fs::remove(out + "/results.csv");
  ASSERT_EQ(run_cli("sweep --collect " + out).exit_code, 0);
  EXPECT_EQ(test::read_file(out + "/results.csv"), table);

  // The same folder with other settings (shorter flights) is refused: its
  // finished runs would stand in the table as runs of these settings.
  const CliResult changed = run_cli("sweep " + file + " --out " + out + " --duration 0.8");
  EXPECT_EQ(changed.exit_code, 1) << changed.out;
  EXPECT_EQ(test::count_lines(changed.out), 1) << changed.out;
  EXPECT_NE(changed.out.find("3 finished runs in " + out + " had other settings"),
            std::string::npos)
      << changed.out;
  EXPECT_NE(changed.out.find("demo_seed=1 (ran with '1.2' where this sweep gives '0.8')"),
            std::string::npos)
      << changed.out;
  EXPECT_EQ(fs::last_write_time(first_status), first_time);
  EXPECT_EQ(test::read_file(out + "/results.csv"), table);
}

}  // namespace
}  // namespace fmc
