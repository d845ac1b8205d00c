// fmc-svil run end to end on a short rendered flight: the same trajectory from
// the EuRoC folder, the ROS1 bag, the ROS 2 bags (MCAP, sqlite3) and the live
// simulator; the outputs a user
// relies on; bad input answered by one line and a non-zero exit; Ctrl-C
// leaves valid files.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>

#include "core/trajectory_io.hpp"
#include "tests/support/cli_runner.hpp"
#include "tests/support/read_file.hpp"

namespace fmc {
namespace {

using test::CliResult;
using test::run_cli;

const std::string kSource = FMC_SOURCE_DIR;
const std::string kFlightConfig = kSource + "/configs/sim/demo.yaml";
// Three seconds at rest (initialisation, the take-off bundle in view), then
// the climb: enough for the whole chain, short enough for a unit test.
constexpr double kSeconds = 4.5;

class Run : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = test::fresh_temp_dir("run");
    // Solves bounded by iterations only, so a loaded machine cannot change
    // the result (the shipped pipeline also bounds each solve's time).
    test::write_text_file(*dir_ + "/pipeline.yaml",
                          "extends: " + kSource +
                              "/configs/pipelines/fmc_svil.yaml\n"
                              "svio: {window: {max_solver_time_s: 100}}\n");
    // ctest runs each test in its own process: the flight is rendered once
    // per build of fmc-svil and shared (written aside, then renamed in place).
    namespace fs = std::filesystem;
    const auto stamp = fs::last_write_time(FMC_CLI).time_since_epoch().count() ^
                       fs::last_write_time(kFlightConfig).time_since_epoch().count();
    flight_ = std::string(std::string(FMC_BINARY_DIR) + "/test_data/run_flight_" +
                          std::to_string(static_cast<unsigned long long>(stamp)));
    if (!fs::is_directory(*flight_)) {
      const std::string aside = *flight_ + ".part" + std::to_string(::getpid());
      fs::create_directories(fs::path(aside).parent_path());
      const CliResult r =
          run_cli("simulate " + kFlightConfig + " --duration " + std::to_string(kSeconds) +
                  " --bag --ros2 mcap --quiet --out " + aside);
      ASSERT_EQ(r.exit_code, 0) << r.out;
      // The same bag in sqlite3, by the converter (a copy of every message).
      const CliResult c = run_cli("bag convert " + aside + "/flight_ros2 " + aside +
                                  "/flight_db3 --storage sqlite3");
      ASSERT_EQ(c.exit_code, 0) << c.out;
      std::error_code ignored;
      fs::rename(aside, *flight_, ignored);  // another process may have won
      fs::remove_all(aside, ignored);
    }
  }
  static void TearDownTestSuite() {
    std::system(("rm -rf " + *dir_).c_str());
    dir_.reset();
    flight_.reset();
  }
  static std::string flight() { return *flight_; }
  static std::string pipeline() { return *dir_ + "/pipeline.yaml"; }
  static CliResult run(const std::string& data, const std::string& out,
                       const std::string& extra = "") {
    return run_cli("run " + pipeline() + " --data " + data + " --out " + out + " --quiet " + extra);
  }
  static inline std::optional<std::string> dir_;
  static inline std::optional<std::string> flight_;
};

double max_position_difference(const Trajectory& a, const Trajectory& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    EXPECT_EQ(a[i].t, b[i].t) << i;
    worst = std::max(worst, (a[i].pose.p - b[i].pose.p).norm());
  }
  return worst;
}

TEST_F(Run, EveryFormatAndTheLiveSimulatorGiveTheSameTrajectory) {
#ifdef FMC_SANITIZED
  // Three runs and a live render take over ctest's 300 s under ASan; the
  // Release build runs this test, the sanitizers see run() in the others.
  GTEST_SKIP() << "too slow under the sanitizers (runs in the Release build)";
#endif
  const std::string out = *dir_ + "/same";
  const CliResult euroc = run(flight(), out + "/euroc");
  ASSERT_EQ(euroc.exit_code, 0) << euroc.out;
  const CliResult bag = run(flight() + "/flight.bag", out + "/bag");
  ASSERT_EQ(bag.exit_code, 0) << bag.out;
  const CliResult mcap = run(flight() + "/flight_ros2", out + "/mcap");
  ASSERT_EQ(mcap.exit_code, 0) << mcap.out;
  const CliResult db3 = run(flight() + "/flight_db3", out + "/db3");
  ASSERT_EQ(db3.exit_code, 0) << db3.out;
  const CliResult live =
      run(kFlightConfig, out + "/live", "--duration " + std::to_string(kSeconds));
  ASSERT_EQ(live.exit_code, 0) << live.out;

  for (const char* file : {"/svio.tum", "/trajectory.tum"}) {
    const Trajectory e = read_trajectory(out + "/euroc" + file);
    ASSERT_GT(e.size(), 30u) << file;  // over a second of output
    // The same images and IMU samples (PNG and mono8 are lossless) through a
    // deterministic pipeline: equal up to float formatting.
    for (const char* other : {"/bag", "/mcap", "/db3", "/live"})
      EXPECT_LT(max_position_difference(e, read_trajectory(out + other + file)), 1e-6)
          << other << file;
  }
  // At rest in front of the take-off bundle, the global pose is right from
  // the first output on: within the ATM's few centimetres (Sec. 4.1).
  const std::string metrics = test::read_file(out + "/euroc/metrics.json");
  EXPECT_NE(metrics.find("\"svio\""), std::string::npos) << metrics;
  const auto rmse_at = metrics.find("\"rmse\": ");
  ASSERT_NE(rmse_at, std::string::npos) << metrics;
  EXPECT_LT(std::stod(metrics.substr(rmse_at + 8)), 0.15) << metrics;
}

// The fixes of each frame (atm.csv: verdict, search) and their poses.
struct AtmLog {
  std::map<std::string, int> searches;  // frames per search kind
  std::vector<std::string> verdicts;
  Trajectory fixes;
};

AtmLog read_atm_log(const std::string& dir) {
  AtmLog log;
  std::istringstream in(test::read_file(dir + "/atm.csv"));
  std::string line;
  const auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::istringstream row(text);
    for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
    return cells;
  };
  std::getline(in, line);
  const std::vector<std::string> header = split(line);
  const auto column = [&](const char* name) {
    const auto it = std::find(header.begin(), header.end(), name);
    EXPECT_NE(it, header.end()) << name << " in " << line;
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t verdict = column("verdict"), search = column("search");
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    if (cells.size() != header.size()) {
      ADD_FAILURE() << dir << "/atm.csv: " << line;
      continue;
    }
    log.verdicts.push_back(cells[verdict]);
    ++log.searches[cells[search]];
  }
  log.fixes = read_trajectory(dir + "/atm.tum");
  return log;
}

// The predicted tag search (graph/tags/tag_search.hpp) against every frame in
// full: the whole frame searched before the first fix and one frame in 30,
// the rest in regions, and the same fixes (the regions are searched in place,
// TagSearchTest).
TEST_F(Run, PredictedTagSearchGivesTheFullSearchsFixes) {
  const std::string out = *dir_ + "/search";
  const CliResult predicted = run(flight(), out + "/predicted", "--set atm.search.predicted=true");
  ASSERT_EQ(predicted.exit_code, 0) << predicted.out;
  EXPECT_NE(predicted.out.find("tag search: "), std::string::npos) << predicted.out;
  const CliResult full = run(flight(), out + "/full", "--set atm.search.predicted=false");
  ASSERT_EQ(full.exit_code, 0) << full.out;
  const AtmLog p = read_atm_log(out + "/predicted"), f = read_atm_log(out + "/full");
  ASSERT_EQ(p.verdicts.size(), f.verdicts.size());
  EXPECT_EQ(f.searches.size(), 1u);
  EXPECT_EQ(f.searches.count("full"), 1u);
  ASSERT_EQ(p.searches.count("regions") * p.searches.count("full"), 1u);
  EXPECT_GT(p.searches.at("regions"), p.searches.at("full"));
  EXPECT_EQ(p.verdicts, f.verdicts);
  ASSERT_GT(f.fixes.size(), 30u);
  ASSERT_EQ(p.fixes.size(), f.fixes.size());
  for (std::size_t i = 0; i < f.fixes.size(); ++i) {
    EXPECT_EQ(p.fixes[i].t, f.fixes[i].t) << i;
    EXPECT_EQ(p.fixes[i].pose.p, f.fixes[i].pose.p) << i;
  }
}

TEST_F(Run, WritesEveryOutputAndTheValuesUsed) {
  const std::string out = *dir_ + "/outputs";
  const CliResult r = run(flight(), out, "--set 'svio.frontend.max_features=190'");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const char* file : {"trajectory.tum", "trajectory_smoothed.tum", "svio.tum", "svio.cov",
                           "atm.tum", "atm.csv", "T_world_IR.txt", "config.resolved.yaml",
                           "timing.json", "metrics.json", "resources.csv", "groundtruth.tum"}) {
    EXPECT_TRUE(std::filesystem::is_regular_file(out + "/" + file)) << file;
  }
  EXPECT_FALSE(read_trajectory(out + "/atm.tum").empty());
  const std::string resolved = test::read_file(out + "/config.resolved.yaml");
  EXPECT_NE(resolved.find("git_revision:"), std::string::npos) << resolved;
  // A value from the file (the extends chain) and a default nobody wrote.
  EXPECT_NE(resolved.find("stereo_gate_m: 0.1"), std::string::npos) << resolved;
  EXPECT_NE(resolved.find("pnp_frames: 15"), std::string::npos) << resolved;
  // A command-line override, and the command that reproduces the run.
  EXPECT_NE(resolved.find("max_features: 190"), std::string::npos) << resolved;
  EXPECT_NE(resolved.find("--set svio.frontend.max_features=190"), std::string::npos) << resolved;
  const std::string timing = test::read_file(out + "/timing.json");
  for (const char* key : {"\"svio_frontend\"", "\"atm\"", "\"fusion\"", "\"real_time_factor\"",
                          "\"peak_resident_mib\""})
    EXPECT_NE(timing.find(key), std::string::npos) << key << " in " << timing;
  const std::string metrics = test::read_file(out + "/metrics.json");
  for (const char* key : {"\"ape\"", "\"median\"", "\"path_length_m\"", "\"duration_s\"",
                          "\"frames\"", "\"alignment\": \"none\"", "\"alignment\": \"origin\""})
    EXPECT_NE(metrics.find(key), std::string::npos) << key << " in " << metrics;
  EXPECT_NE(r.out.find("FMC-SVIL (online)"), std::string::npos) << r.out;
  // fuse on the run's logs finds their covariances beside them.
  const CliResult fused = run_cli("fuse " + pipeline() + " --odom " + out + "/svio.tum --fixes " +
                                  out + "/atm.tum --out " + out + "/fused");
  ASSERT_EQ(fused.exit_code, 0) << fused.out;
  EXPECT_NE(fused.out.find("covariances of " + out + "/svio.tum from " + out + "/svio.cov"),
            std::string::npos)
      << fused.out;
}

TEST_F(Run, SvioOnlyPipelineHasNoWorldFrame) {
  const std::string out = *dir_ + "/svio_only";
  const CliResult r = run_cli("run " + kSource + "/configs/pipelines/svio_only.yaml --data " +
                              flight() + " --out " + out + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_FALSE(read_trajectory(out + "/svio.tum").empty());
  EXPECT_TRUE(test::read_file(out + "/trajectory.tum").empty());
  EXPECT_FALSE(std::filesystem::exists(out + "/T_world_IR.txt"));
}

// APE RMSE of `estimate` against `truth` (world frame, no alignment), poses
// matched to the nearest truth stamp within 5 ms.
double ape_rmse(const Trajectory& estimate, const Trajectory& truth) {
  double sum = 0.0;
  std::size_t n = 0, j = 0;
  for (const StampedPose& e : estimate) {
    while (j + 1 < truth.size() && std::llabs(truth[j + 1].t - e.t) <= std::llabs(truth[j].t - e.t))
      ++j;
    if (truth.empty() || std::llabs(truth[j].t - e.t) > 5'000'000) continue;
    sum += (e.pose.p - truth[j].pose.p).squaredNorm();
    ++n;
  }
  EXPECT_GT(n, 0u);
  return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 1e9;
}

// Tags inside the window (configs/pipelines/fmc_svil_tight.yaml): the first
// fix places IR in the world, the online output is the window's world pose
// from then on, and it is no worse than the paper pipeline's on the same
// flight (the take-off bundle in view throughout).
TEST_F(Run, TagsInsideTheWindowPlaceItInTheWorld) {
  const std::string out = *dir_ + "/tight";
  test::write_text_file(*dir_ + "/tight.yaml", "extends: " + kSource +
                                                   "/configs/pipelines/fmc_svil_tight.yaml\n"
                                                   "svio: {window: {max_solver_time_s: 100}}\n");
  const CliResult r = run_cli("run " + *dir_ + "/tight.yaml --data " + flight() + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("IR placed in the world at "), std::string::npos) << r.out;
  const Trajectory online = read_trajectory(out + "/trajectory.tum");
  const Trajectory fixes = read_trajectory(out + "/atm.tum");
  ASSERT_FALSE(online.empty());
  ASSERT_FALSE(fixes.empty());
  EXPECT_GE(online.front().t, fixes.front().t) << "no world pose before the first fix";
  const Trajectory truth = read_trajectory(out + "/groundtruth.tum");
  const CliResult paper = run(flight(), *dir_ + "/tight_paper");
  ASSERT_EQ(paper.exit_code, 0) << paper.out;
  const double tight_m = ape_rmse(online, truth);
  const double paper_m = ape_rmse(read_trajectory(*dir_ + "/tight_paper/trajectory.tum"), truth);
  std::printf("online APE RMSE: tags inside the window %.4f m, the paper's fusion %.4f m\n",
              tight_m, paper_m);
  EXPECT_LE(tight_m, paper_m);
}

// Bad input: one line naming what is wrong, a non-zero exit, no crash.
void expect_one_line_error(const CliResult& r, const std::string& needle) {
  EXPECT_NE(r.exit_code, 0) << r.out;
  EXPECT_LT(r.exit_code, 128) << "crashed: " << r.out;
  EXPECT_NE(r.out.find(needle), std::string::npos) << r.out;
  EXPECT_EQ(test::count_lines(r.out), 1) << r.out;
}

std::string copy_flight(const std::string& from, const std::string& to) {
  std::filesystem::remove_all(to);
  std::filesystem::copy(from, to, std::filesystem::copy_options::recursive);
  return to;
}

TEST_F(Run, OverrideOfAMistypedKeySuggestsTheRightOne) {
  const CliResult r = run(flight(), *dir_ + "/typo", "--set svio.window.keyframse=5");
  expect_one_line_error(r, "unknown key 'keyframse'; did you mean 'keyframes'?");
  const CliResult list = run(flight(), *dir_ + "/typo", "--set 'fusion.factors[imu].weight=1'");
  expect_one_line_error(list, "no element with type 'imu'");
}

TEST_F(Run, BagMissingATopicNamesIt) {
  const std::string topics = test::write_text_file(
      *dir_ + "/topics.yaml",
      "extends: " + pipeline() + "\nsensors: {topics: {cam1: /camera/right/missing}}\n");
  expect_one_line_error(run_cli("run " + topics + " --data " + flight() +
                                "/flight.bag --quiet --out " + *dir_ + "/bad_topic"),
                        "/camera/right/missing");
}

TEST_F(Run, TruncatedBagIsAnError) {
  const std::string bag = *dir_ + "/truncated/flight.bag";
  std::filesystem::create_directories(*dir_ + "/truncated");
  for (const char* f : {"camchain.yaml", "imu.yaml", "tag_map.yaml"})
    std::filesystem::copy_file(flight() + "/" + f, *dir_ + "/truncated/" + f);
  std::filesystem::copy_file(flight() + "/flight.bag", bag);
  std::filesystem::resize_file(bag, std::filesystem::file_size(bag) / 2);
  expect_one_line_error(run(bag, *dir_ + "/truncated_out"), "flight.bag: truncated ROS1 bag");
}

TEST_F(Run, FolderWithoutImuNamesTheFile) {
  const std::string data = copy_flight(flight(), *dir_ + "/no_imu");
  std::filesystem::remove_all(data + "/mav0/imu0");
  expect_one_line_error(run(data, *dir_ + "/no_imu_out"), "imu0");
}

TEST_F(Run, ImagesOfTheWrongSizeNameTheFile) {
  const std::string data = copy_flight(flight(), *dir_ + "/wrong_size");
  std::string camchain = test::read_file(data + "/camchain.yaml");
  for (std::size_t at = camchain.find("[848, 480]"); at != std::string::npos;
       at = camchain.find("[848, 480]"))
    camchain.replace(at, 10, "[640, 480]");
  test::write_text_file(data + "/camchain.yaml", camchain);
  expect_one_line_error(run(data, *dir_ + "/wrong_size_out"), "the calibration says 640x480");
}

// Rewrites one data line (1-based, after the header) of an EuRoC IMU CSV.
std::string edit_imu(const std::string& data, int line,
                     const std::function<std::string(const std::string&)>& edit) {
  const std::string path = data + "/mav0/imu0/data.csv";
  std::istringstream in(test::read_file(path));
  std::string text, row;
  for (int n = 0; std::getline(in, row); ++n) text += (n == line ? edit(row) : row) + "\n";
  test::write_text_file(path, text);
  return path;
}

// Drops the IMU CSV's samples whose time since the first sample (s) `drop`
// says; returns how many went and the first sample's stamp.
struct DroppedImu {
  int count = 0;
  long long first_ns = -1;
};
DroppedImu drop_imu_samples(const std::string& data, const std::function<bool(double)>& drop) {
  const std::string path = data + "/mav0/imu0/data.csv";
  std::istringstream in(test::read_file(path));
  std::string text, row;
  long long first = -1;
  int removed = 0;
  for (int n = 0; std::getline(in, row); ++n) {
    if (n > 0) {
      const long long t = std::stoll(row.substr(0, row.find(',')));
      if (first < 0) first = t;
      if (drop(1e-9 * static_cast<double>(t - first))) {
        ++removed;
        continue;
      }
    }
    text += row + "\n";
  }
  test::write_text_file(path, text);
  return {removed, first};
}

TEST_F(Run, NonMonotonicImuStampsNameTheLine) {
  const std::string data = copy_flight(flight(), *dir_ + "/backwards");
  edit_imu(data, 10, [](const std::string& row) {
    return std::to_string(std::stoll(row.substr(0, row.find(','))) - 1000000000LL) +
           row.substr(row.find(','));
  });
  expect_one_line_error(run(data, *dir_ + "/backwards_out"), "data.csv:11");
}

// Half a second without IMU samples in flight (a USB reset). Bridged (the
// default, svio.health.max_bridged_imu_gap_s 1 s): the preintegration spans
// the gap with the noise of unmeasured motion, the frames inside are tracked
// and posed, nothing restarts. Not bridged: the frames inside are dropped, the
// first after it restarts the window (diverged, "IMU gap", in frames.csv and
// metrics.json) and the poses go on after it.
TEST_F(Run, AnImuGapIsBridgedOrRestartsTheWindowAndThePosesGoOn) {
  const std::string data = copy_flight(flight(), *dir_ + "/imu_gap");
  const DroppedImu dropped = drop_imu_samples(data, [](double t) { return t >= 3.6 && t < 4.1; });
  ASSERT_GT(dropped.count, 90);
  const long long first = dropped.first_ns;
  const std::string bridged_out = *dir_ + "/imu_gap_bridged";
  const CliResult bridged = run(data, bridged_out);
  ASSERT_EQ(bridged.exit_code, 0) << bridged.out;
  const std::string bridged_metrics = test::read_file(bridged_out + "/metrics.json");
  EXPECT_NE(bridged_metrics.find("\"imu_gaps\": 1, \"imu_gaps_bridged\": 1"), std::string::npos)
      << bridged_metrics;
  EXPECT_NE(bridged_metrics.find("\"restarts\": 0"), std::string::npos) << bridged_metrics;
  int inside = 0;
  for (const StampedPose& p : read_trajectory(bridged_out + "/svio.tum")) {
    EXPECT_TRUE(p.pose.p.allFinite());
    inside += p.t > first + 3'605'000'000LL && p.t < first + 4'100'000'000LL;
  }
  EXPECT_GE(inside, 14);  // the 15 frames inside, tracked and posed

  const std::string out = *dir_ + "/imu_gap_out";
  const CliResult r = run(data, out, "--set svio.health.max_bridged_imu_gap_s=0");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("frames not estimated: 15 in 1 IMU gaps"), std::string::npos) << r.out;
  EXPECT_NE(test::read_file(out + "/frames.csv").find("IMU gap of 0.5"), std::string::npos);
  const std::string metrics = test::read_file(out + "/metrics.json");
  EXPECT_NE(metrics.find("\"restarts\": 1"), std::string::npos) << metrics;
  const Trajectory svio = read_trajectory(out + "/svio.tum");
  ASSERT_FALSE(svio.empty());
  EXPECT_GT(svio.back().t, first + 4'300'000'000LL);
  for (const StampedPose& p : svio) {
    EXPECT_TRUE(p.pose.p.allFinite());
    // No frame inside the gap has a pose.
    EXPECT_FALSE(p.t > first + 3'605'000'000LL && p.t < first + 4'100'000'000LL) << p.t;
  }
}

// Research reruns are exact: three runs of the same flight write the same
// bytes, with the tag detectors' threads beside SVIO (their allocations move
// the window's parameter blocks in the heap; the solve's order does not
// follow them, SlidingWindowEstimator::solve_window).
TEST_F(Run, RerunsAreBitIdentical) {
  std::vector<std::map<std::string, std::string>> runs;
  for (int i = 0; i < 3; ++i) {
    const std::string out = *dir_ + "/rerun_" + std::to_string(i);
    const CliResult r = run(flight(), out);
    ASSERT_EQ(r.exit_code, 0) << r.out;
    std::map<std::string, std::string> files;
    for (const char* f : {"svio.tum", "svio.cov", "trajectory.tum", "trajectory_smoothed.tum",
                          "atm.tum", "T_world_IR.txt"})
      files[f] = test::read_file(out + "/" + f);
    runs.push_back(std::move(files));
  }
  ASSERT_GT(runs[0]["svio.cov"].size(), 1000u);
  for (int i = 1; i < 3; ++i)
    for (const auto& [name, text] : runs[0])
      EXPECT_TRUE(runs[static_cast<std::size_t>(i)][name] == text) << name << ", run " << i + 1;
}

// The IMU ends before the camera: the frames after its last sample cannot be
// estimated; they are counted (metrics.json) and said, not silently lost.
TEST_F(Run, FramesAfterTheImusEndAreCountedAndSaid) {
  const std::string data = copy_flight(flight(), *dir_ + "/imu_ends");
  ASSERT_GT(drop_imu_samples(data, [](double t) { return t > 4.0; }).count, 90);
  const std::string out = *dir_ + "/imu_ends_out";
  const CliResult r = run(data, out);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  // 30 Hz frames from 4.0 to 4.5 s.
  EXPECT_NE(r.out.find("after the IMU's last sample"), std::string::npos) << r.out;
  const std::string metrics = test::read_file(out + "/metrics.json");
  const auto at = metrics.find("\"frames_after_imu\": ");
  ASSERT_NE(at, std::string::npos) << metrics;
  const int after = std::stoi(metrics.substr(at + 20));
  EXPECT_GE(after, 13);
  EXPECT_LE(after, 16);
}

TEST_F(Run, NanImuSampleNamesTheLine) {
  const std::string data = copy_flight(flight(), *dir_ + "/nan");
  edit_imu(data, 20, [](const std::string& row) {
    return row.substr(0, row.find(',')) + ",nan,0,0,0,0,9.81";
  });
  expect_one_line_error(run(data, *dir_ + "/nan_out"), "data.csv:21");
}

TEST_F(Run, TagMapListingAnIdTwiceIsAnError) {
  const std::string data = copy_flight(flight(), *dir_ + "/twice");
  std::string map = test::read_file(data + "/tag_map.yaml");
  const auto first = map.find("{id: 1,");
  ASSERT_NE(first, std::string::npos) << map.substr(0, 400);
  map.replace(first, 7, "{id: 0,");
  test::write_text_file(data + "/tag_map.yaml", map);
  expect_one_line_error(run(data, *dir_ + "/twice_out"), "appears twice");
}

// Every tag size in the wrong unit (0.016 for 0.16 m): each monocular pose is
// ten times too near and left and right still agree within the baseline, so
// only the stereo pair's own measure of the tags (frontends/tag_pose.hpp)
// tells; the fixes are refused and counted, and one line says why.
TEST_F(Run, TagSizesInTheWrongUnitAreRefusedAndSaidOnce) {
  const std::string data = copy_flight(flight(), *dir_ + "/wrong_unit");
  std::string map = test::read_file(data + "/tag_map.yaml");
  int replaced = 0;
  for (auto at = map.find("size: 0.16,"); at != std::string::npos; at = map.find("size: 0.16,")) {
    map.replace(at, 11, "size: 0.016,");
    ++replaced;
  }
  ASSERT_GT(replaced, 4) << map.substr(0, 400);
  test::write_text_file(data + "/tag_map.yaml", map);
  const std::string out = *dir_ + "/wrong_unit_out";
  const CliResult r = run(data, out);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string said = "times their size in the tag map";
  const auto first = r.out.find(said);
  ASSERT_NE(first, std::string::npos) << r.out;
  EXPECT_EQ(r.out.find(said, first + 1), std::string::npos) << "said more than once:\n" << r.out;
  const std::string metrics = test::read_file(out + "/metrics.json");
  EXPECT_NE(metrics.find("\"scale_mismatch\": "), std::string::npos) << metrics;
  EXPECT_EQ(metrics.find("\"accepted\": "), std::string::npos) << metrics;
  EXPECT_EQ(test::read_file(out + "/atm.tum").find_first_of("0123456789"), std::string::npos);
}

// Ctrl-C or a SIGTERM (a job scheduler's) midway: every output is finished,
// the smoothed trajectory and the metrics included, with 128 + the signal.
// A SIGKILL (the out-of-memory killer's) finishes nothing, but every file it
// leaves ends in a whole line, and fuse reprocesses them (svio.tum with its
// svio.cov beside it, atm.tum). The runs go side by side (the wait for their
// first poses is the cost).
TEST_F(Run, InterruptLeavesValidTrajectories) {
  const std::vector<int> signals = {SIGINT, SIGTERM, SIGKILL};
  std::vector<pid_t> children;
  const auto out_for = [&](int signal) { return *dir_ + "/interrupted_" + std::to_string(signal); };
  for (const int signal : signals) {
    const std::string out = out_for(signal), log = out + ".log";
    // The whole two-minute demo flight, rendered live: the signal comes once
    // some poses are out (however slow the machine), long before the end.
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(fd, 1);
      dup2(fd, 2);
      const std::string pipeline_path = pipeline();
      execl(FMC_CLI, FMC_CLI, "run", pipeline_path.c_str(), "--data", kFlightConfig.c_str(),
            "--out", out.c_str(), "--quiet", static_cast<char*>(nullptr));
      _exit(127);
    }
    children.push_back(child);
  }
  for (std::size_t k = 0; k < signals.size(); ++k) {
    const std::string out = out_for(signals[k]), log = out + ".log";
    const auto lines = [&] { return test::count_lines(test::read_file(out + "/svio.tum")); };
    for (int waited = 0; lines() < 20 && waited < 3000; ++waited) usleep(100000);  // <= 300 s
    const int written_before = lines();
    kill(children[k], signals[k]);
    int status = 0;
    ASSERT_EQ(waitpid(children[k], &status, 0), children[k]);
    EXPECT_GE(written_before, 20) << test::read_file(log);
    const Trajectory svio = read_trajectory(out + "/svio.tum");  // parses: every line complete
    EXPECT_GE(static_cast<int>(svio.size()), written_before);
    if (signals[k] == SIGKILL) {
      ASSERT_TRUE(WIFSIGNALED(status)) << test::read_file(log);
      for (const char* file : {"svio.tum", "svio.cov", "trajectory.tum", "atm.csv", "frames.csv"}) {
        const std::string text = test::read_file(out + "/" + file);
        EXPECT_TRUE(text.empty() || text.back() == '\n') << file << " ends mid-line";
      }
      const CliResult fused = run_cli("fuse " + pipeline() + " --odom " + out + "/svio.tum" +
                                      " --fixes " + out + "/atm.tum --out " + out + "/fused");
      EXPECT_EQ(fused.exit_code, 0) << fused.out;
      continue;
    }
    ASSERT_TRUE(WIFEXITED(status)) << test::read_file(log);
    EXPECT_EQ(WEXITSTATUS(status), 128 + signals[k]) << test::read_file(log);
    for (const char* file : {"timing.json", "metrics.json", "trajectory_smoothed.tum"})
      EXPECT_TRUE(std::filesystem::is_regular_file(out + "/" + file)) << file << ", " << signals[k];
    EXPECT_NE(test::read_file(log).find("(interrupted)"), std::string::npos)
        << test::read_file(log);
  }
}

// `run --resume DIR` after a kill: a kill leaves each per-frame file at its
// own point (atm.csv ahead, then svio.tum, svio.cov, frames.csv and
// trajectory.tum, the order a frame writes them), its last line cut short.
// Made here from a whole run at two points, the resumed run ends with every
// stamp of the whole run once, the logged part unchanged and the rest the
// whole run's (a mid-flight warm start is measured in experiments/faults).
TEST_F(Run, AKilledRunResumesFromItsLastCompleteFrame) {
  namespace fs = std::filesystem;
  const std::string whole = *dir_ + "/resume_whole";
  const CliResult r = run(flight(), whole);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const Trajectory whole_svio = read_trajectory(whole + "/svio.tum");
  const Trajectory whole_online = read_trajectory(whole + "/trajectory.tum");
  ASSERT_GE(whole_svio.size(), 30u);
  const auto lines_of = [](const std::string& path) {
    std::vector<std::string> lines;
    std::istringstream in(test::read_file(path));
    for (std::string line; std::getline(in, line);) lines.push_back(line + "\n");
    return lines;
  };
  // The first `count` lines of `path` (after `header` ones) and half of the next.
  const auto cut = [&](const std::string& path, std::size_t header, std::size_t count) {
    const std::vector<std::string> lines = lines_of(path);
    std::string text;
    for (std::size_t i = 0; i < std::min(lines.size(), header + count); ++i) text += lines[i];
    if (header + count < lines.size())
      text += lines[header + count].substr(0, lines[header + count].size() / 2);
    test::write_text_file(path, text);
  };
  for (const double fraction : {0.3, 0.7}) {
    const std::string out = *dir_ + "/resume_" + std::to_string(static_cast<int>(fraction * 10));
    fs::remove_all(out);
    fs::create_directories(out);
    for (const char* f :
         {"config.resolved.yaml", "groundtruth.tum", "resources.csv", "atm.tum", "atm.cov",
          "atm.csv", "svio.tum", "svio.cov", "frames.csv", "trajectory.tum"})
      fs::copy_file(whole + "/" + f, out + "/" + f);
    const std::size_t k = static_cast<std::size_t>(fraction * whole_svio.size());
    const TimeNs t_k = whole_svio[k].t;
    std::size_t online_before = 0, atm_before = 0;
    while (online_before < whole_online.size() && whole_online[online_before].t < t_k)
      ++online_before;
    for (const std::string& line : lines_of(whole + "/atm.csv"))
      atm_before += line.rfind("t_s", 0) != 0 && parse_seconds(line.substr(0, line.find(','))) <=
                                                     std::optional<TimeNs>(t_k + 100'000'000);
    cut(out + "/atm.csv", 1, atm_before);
    cut(out + "/svio.tum", 0, k + 2);
    cut(out + "/svio.cov", 0, k + 1);
    cut(out + "/frames.csv", 1, k + 1);  // frames 0..k: the last complete one is k
    cut(out + "/trajectory.tum", 0, online_before);
    const CliResult resumed =
        run_cli("run " + pipeline() + " --data " + flight() + " --resume " + out + " --quiet");
    ASSERT_EQ(resumed.exit_code, 0) << resumed.out;
    const Trajectory svio = read_trajectory(out + "/svio.tum");
    const Trajectory online = read_trajectory(out + "/trajectory.tum");
    // Every stamp once; the frames up to the last complete one as logged.
    ASSERT_EQ(svio.size(), whole_svio.size());
    ASSERT_EQ(online.size(), whole_online.size());
    double after = 0.0;
    for (std::size_t i = 0; i < svio.size(); ++i) {
      ASSERT_EQ(svio[i].t, whole_svio[i].t) << i;
      if (i <= k)
        EXPECT_EQ(svio[i].pose.p, whole_svio[i].pose.p) << i;
      else
        after = std::max(after, (svio[i].pose.p - whole_svio[i].pose.p).norm());
    }
    for (std::size_t i = 0; i < online.size(); ++i) ASSERT_EQ(online[i].t, whole_online[i].t) << i;
    EXPECT_EQ(test::count_lines(test::read_file(out + "/frames.csv")),
              1 + static_cast<int>(svio.size()));
    EXPECT_EQ(test::count_lines(test::read_file(out + "/atm.csv")),
              test::count_lines(test::read_file(whole + "/atm.csv")));
    // The fresh window starts 3 s before the cut, here at SVIO's first frame
    // from its logged state with the start prior, as the whole run's window
    // did from the stationary start: the same run again, but for the state
    // rounded to the logs' 9 decimals (1e-9 m and rad; the window solves
    // keep such a difference at that scale over a few seconds).
    std::printf(
        "resumed at %.1f %% (%zu of %zu frames): SVIO at most %.2e m from the whole run's\n",
        100.0 * fraction, k + 1, whole_svio.size(), after);
    EXPECT_LT(after, 1e-4);
    const std::string metrics = test::read_file(out + "/metrics.json");
    EXPECT_NE(metrics.find("\"resumed_at_s\": " + format_seconds(t_k)), std::string::npos)
        << metrics;
  }
  // Another pipeline, or nothing to resume: refused, and nothing is cut.
  const std::string out = *dir_ + "/resume_3";
  const std::string before = test::read_file(out + "/svio.tum");
  const CliResult other = run_cli("run " + pipeline() + " --data " + flight() + " --resume " + out +
                                  " --quiet --set svio.window.keyframes=12");
  EXPECT_EQ(other.exit_code, 2) << other.out;
  EXPECT_NE(other.out.find(out + "/config.resolved.yaml: the run there used other values under "
                                 "'svio'"),
            std::string::npos)
      << other.out;
  EXPECT_EQ(test::read_file(out + "/svio.tum"), before);
  const CliResult empty = run_cli("run " + pipeline() + " --data " + flight() + " --resume " +
                                  *dir_ + "/no_such_run --quiet");
  EXPECT_NE(empty.exit_code, 0);
  EXPECT_NE(empty.out.find("no_such_run/svio.tum: cannot read"), std::string::npos) << empty.out;
}

// `svio:` with nothing under it would run on hidden defaults: refused.
TEST_F(Run, AnEmptySectionIsAnError) {
  const std::string config =
      test::write_text_file(*dir_ + "/null_svio.yaml", "extends: " + pipeline() + "\nsvio:\n");
  const CliResult r =
      run_cli("run " + config + " --data " + flight() + " --out " + *dir_ + "/null_svio --quiet");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("section 'svio' is empty (null)"), std::string::npos) << r.out;
}

// A full disk: the first pose that cannot be written stops the run with the
// file and the reason, and nothing claims it was written.
TEST_F(Run, AFullDiskIsAnErrorNeverWrote) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const std::string out = *dir_ + "/disk_full";
  std::filesystem::create_directories(out);
  std::filesystem::create_symlink("/dev/full", out + "/trajectory.tum");
  const CliResult r = run(flight(), out);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find(out + "/trajectory.tum: write failed (No space left on device)"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("wrote"), std::string::npos) << r.out;
  EXPECT_FALSE(read_trajectory(out + "/svio.tum").empty()) << "the other outputs are kept";
}

}  // namespace
}  // namespace fmc
