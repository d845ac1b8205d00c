// The fmc-svil program as a user meets it: help for every command, and bad
// input answered by one line naming the file and the key or line, a non-zero
// exit and no crash.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "core/trajectory_io.hpp"
#include "tests/support/cli_runner.hpp"
#include "tests/support/read_file.hpp"

namespace fmc {
namespace {

using Result = test::CliResult;
Result run(const std::string& arguments) { return test::run_cli(arguments); }
std::string temp_dir(const std::string& name) { return test::fresh_temp_dir(name); }
std::string write_file(const std::string& path, const std::string& text) {
  return test::write_text_file(path, text);
}
using test::count_lines;

const std::string kPipeline = std::string(FMC_SOURCE_DIR) + "/configs/pipelines/fmc_fusion.yaml";

class Cli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    flight_ = temp_dir("flight");
    const Result r = run("simulate-drift " + std::string(FMC_SOURCE_DIR) +
                         "/configs/sim/fusion_demo.yaml --out " + *flight_);
    ASSERT_EQ(r.exit_code, 0) << r.out;
  }
  static void TearDownTestSuite() {
    std::system(("rm -rf " + *flight_).c_str());
    flight_.reset();
  }
  static inline std::optional<std::string> flight_;
};

TEST_F(Cli, EveryCommandHasHelp) {
  for (const char* command :
       {"fuse", "eval", "factors", "simulate-drift", "check-config", "replay", "lab", "svio"}) {
    const Result r = run(std::string(command) + " --help");
    EXPECT_EQ(r.exit_code, 0) << command;
    EXPECT_NE(r.out.find(std::string("usage: fmc-svil ") + command), std::string::npos) << r.out;
  }
  const Result top = run("--help");
  EXPECT_EQ(top.exit_code, 0);
  EXPECT_NE(top.out.find("fuse"), std::string::npos);
}

TEST_F(Cli, UsageErrorsExitTwo) {
  EXPECT_EQ(run("nonsense").exit_code, 2);
  const Result r = run("eval --gt a.tum");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("missing required option '--est EST'"), std::string::npos) << r.out;
  EXPECT_EQ(run("eval --gt a --est b --align sideways").exit_code, 2);
  const std::string demo = std::string(FMC_SOURCE_DIR) + "/configs/sim/demo.yaml";
  const Result start = run("svio " + kPipeline + " --sim " + demo + " --out unused --start -1");
  EXPECT_EQ(start.exit_code, 2);
  EXPECT_NE(start.out.find("--start must not be negative"), std::string::npos) << start.out;
  const Result late =
      run("svio " + kPipeline + " --sim " + demo + " --out unused --start 5 --duration 4");
  EXPECT_EQ(late.exit_code, 2);
  EXPECT_NE(late.out.find("--start must be before the end of --duration"), std::string::npos)
      << late.out;
}

TEST_F(Cli, MalformedYamlIsOneLineNamingTheFile) {
  const std::string dir = temp_dir("malformed");
  const std::string config =
      write_file(dir + "/p.yaml", "fusion:\n  factors: [ {type: relative_pose\n");
  const Result r = run("fuse " + config + " --odom " + *flight_ + "/odom.tum --fixes " + *flight_ +
                       "/atm.tum --out " + dir);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(count_lines(r.out), 1) << r.out;
  EXPECT_NE(r.out.find(config + ":"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("malformed YAML"), std::string::npos) << r.out;
}

TEST_F(Cli, UnknownFactorNameListsTheValidOnes) {
  const std::string dir = temp_dir("unknown");
  const std::string config =
      write_file(dir + "/p.yaml",
                 "fusion:\n  factors:\n    - {type: relative_pose}\n    - {type: absolut_pose}\n");
  const Result r = run("fuse " + config + " --odom " + *flight_ + "/odom.tum --fixes " + *flight_ +
                       "/atm.tum --out " + dir);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(count_lines(r.out), 1) << r.out;
  EXPECT_NE(
      r.out.find(config +
                 ":4: fusion.factors[1].type: unknown factor type 'absolut_pose'; did you mean "
                 "'absolute_pose'? (valid: absolute_pose, anchored_bundle_tag, bundle_tag, "
                 "imu_preintegration, "
                 "marginalization_prior, "
                 "relative_pose, stereo_depth, stereo_reprojection, tag_photometric_patch)"),
      std::string::npos)
      << r.out;
}

TEST_F(Cli, MissingKeyNamesIt) {
  const std::string dir = temp_dir("missing");
  const std::string config = write_file(dir + "/p.yaml", "fusion:\n  horizon_s: 30\n");
  const Result r = run("fuse " + config + " --odom " + *flight_ + "/odom.tum --fixes " + *flight_ +
                       "/atm.tum --out " + dir);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(count_lines(r.out), 1) << r.out;
  EXPECT_NE(r.out.find(config + ":2: fusion: missing required key 'factors'"), std::string::npos)
      << r.out;
}

TEST_F(Cli, BadTumLineNamesFileAndLine) {
  const std::string dir = temp_dir("badtum");
  const std::string odom =
      write_file(dir + "/odom.tum", "0.0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 1\n0.2 0 0 x 0 0 0 1\n");
  const Result r = run("fuse " + kPipeline + " --odom " + odom + " --fixes " + *flight_ +
                       "/atm.tum --out " + dir);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(count_lines(r.out), 1) << r.out;
  EXPECT_NE(r.out.find(odom + ":3: expected a number for z, got 'x'"), std::string::npos) << r.out;
  const Result e = run("eval --gt " + odom + " --est " + *flight_ + "/odom.tum");
  EXPECT_EQ(e.exit_code, 1);
  EXPECT_NE(e.out.find(odom + ":3:"), std::string::npos) << e.out;
  // An empty file or a directory is named, not "0 pose pairs".
  const std::string empty = write_file(dir + "/empty.tum", "# t x y z qx qy qz qw\n");
  const Result none = run("eval --gt " + empty + " --est " + *flight_ + "/odom.tum");
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_NE(none.out.find(empty + ": no poses (empty or comments only)"), std::string::npos)
      << none.out;
  const Result folder = run("eval --gt " + dir + " --est " + *flight_ + "/odom.tum");
  EXPECT_EQ(folder.exit_code, 1);
  EXPECT_NE(folder.out.find(dir + ": is a directory, not a file"), std::string::npos) << folder.out;
}

TEST_F(Cli, FuseWritesTrajectoriesAndMetrics) {
  const std::string dir = temp_dir("fuse");
  const Result r =
      run("fuse " + kPipeline + " --odom " + *flight_ + "/odom.tum --fixes " + *flight_ +
          "/atm.tum --gt " + *flight_ + "/gt.tum --out " + dir + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("fused (smoothed)"), std::string::npos) << r.out;
  EXPECT_EQ(read_tum(dir + "/trajectory.tum").size(), read_tum(*flight_ + "/odom.tum").size());
  EXPECT_EQ(read_tum(dir + "/online.tum").size(), read_tum(*flight_ + "/odom.tum").size());
  std::stringstream metrics;
  metrics << std::ifstream(dir + "/metrics.json").rdbuf();
  for (const char* key :
       {"\"ape\": {\"rmse\"", "\"median\"", "\"std\"", "\"pairs\"", "\"online\"", "\"odometry\""}) {
    EXPECT_NE(metrics.str().find(key), std::string::npos) << key << " in " << metrics.str();
  }
  // eval on the written trajectory gives the figure fuse printed into metrics.json.
  const Result e = run("eval --gt " + *flight_ + "/gt.tum --est " + dir + "/trajectory.tum --json");
  ASSERT_EQ(e.exit_code, 0) << e.out;
  const std::string ape = e.out.substr(0, e.out.find("\"rpe\""));
  EXPECT_NE(metrics.str().find(ape.substr(0, 40)), std::string::npos)
      << ape << " vs " << metrics.str();
}

TEST_F(Cli, ReplayOfASavedGraphReproducesTheFusedTrajectory) {
  const std::string dir = temp_dir("replay");
  const Result fuse = run("fuse " + kPipeline + " --odom " + *flight_ + "/odom.tum --fixes " +
                          *flight_ + "/atm.tum --out " + dir + " --quiet --save-graph");
  ASSERT_EQ(fuse.exit_code, 0) << fuse.out;
  const Result replay =
      run("replay " + dir + "/graph.txt --config " + kPipeline + " --out " + dir + "/replay.tum");
  ASSERT_EQ(replay.exit_code, 0) << replay.out;
  const Trajectory fused = read_tum(dir + "/trajectory.tum");
  const Trajectory replayed =
      read_tum(dir + "/replay.tum");  // also holds the interpolated fix nodes
  ASSERT_GE(replayed.size(), fused.size());
  std::size_t j = 0;
  for (const auto& pose : fused) {
    while (j < replayed.size() && replayed[j].t < pose.t) ++j;
    ASSERT_LT(j, replayed.size());
    ASSERT_EQ(replayed[j].t, pose.t);
    EXPECT_LT((replayed[j].pose.p - pose.pose.p).norm(), 1e-9);  // both printed with 9 decimals
  }
  // The graph cut at a line boundary (a copy stopped midway) is named as cut.
  const std::string graph = test::read_file(dir + "/graph.txt");
  const std::string cut =
      write_file(dir + "/cut.txt", graph.substr(0, graph.rfind('\n', graph.size() / 2) + 1));
  const Result truncated = run("replay " + cut + " --out " + dir + "/cut.tum");
  EXPECT_EQ(truncated.exit_code, 1) << truncated.out;
  EXPECT_NE(truncated.out.find(cut + ": truncated graph (no 'end' line"), std::string::npos)
      << truncated.out;
}

TEST_F(Cli, CheckConfigValidatesAtmAndFrontend) {
  const Result ok = run("check-config " + kPipeline + " --kind pipeline");
  ASSERT_EQ(ok.exit_code, 0) << ok.out;
  EXPECT_NE(ok.out.find("atm: estimator bundle_stereo, stereo gate 0.100 m"), std::string::npos)
      << ok.out;
  EXPECT_NE(
      ok.out.find("svio frontend: 150-200 features on a 4x6 grid, stereo matching every_frame"),
      std::string::npos)
      << ok.out;
  EXPECT_NE(
      ok.out.find("svio window: 10 keyframes, factors: imu_preintegration, stereo_reprojection "
                  "(left), stereo_reprojection (right), stereo_depth, marginalization_prior"),
      std::string::npos)
      << ok.out;
  const std::string dir = temp_dir("check_atm");
  const std::string bad = write_file(
      dir + "/p.yaml", "fusion:\n  factors: [{type: relative_pose}]\natm:\n  stereo_gate: 0.1\n");
  const Result e = run("check-config " + bad + " --kind pipeline");
  EXPECT_EQ(e.exit_code, 1);
  EXPECT_EQ(count_lines(e.out), 1) << e.out;
  EXPECT_NE(e.out.find(bad + ":4: atm.stereo_gate: unknown key 'stereo_gate'; did you mean "
                             "'stereo_gate_m'?"),
            std::string::npos)
      << e.out;
}

// Every shipped pipeline passes check-config; a fusion section alone is a
// pipeline for fuse and replay, but beside svio the fusion needs an atm.
TEST_F(Cli, CheckConfigAcceptsEveryShippedPipelineAndFusionAloneForFuse) {
  const std::string pipelines = std::string(FMC_SOURCE_DIR) + "/configs/pipelines";
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(pipelines)) {
    if (entry.path().extension() != ".yaml") continue;
    const Result r = run("check-config " + entry.path().string());
    EXPECT_EQ(r.exit_code, 0) << r.out;
    ++checked;
  }
  EXPECT_GE(checked, 5);
  const Result fusion_only = run("check-config " + pipelines + "/fmc_fusion_covariance.yaml");
  EXPECT_NE(fusion_only.out.find("pipeline: fusion only (for fmc-svil fuse and replay)"),
            std::string::npos)
      << fusion_only.out;
  const std::string dir = temp_dir("check_fusion_svio");
  const std::string no_atm =
      write_file(dir + "/p.yaml",
                 "svio:\n  window: {keyframes: 8}\nfusion:\n  factors: [{type: relative_pose}]\n");
  const Result e = run("check-config " + no_atm);
  EXPECT_EQ(e.exit_code, 1);
  EXPECT_EQ(count_lines(e.out), 1) << e.out;
  EXPECT_NE(e.out.find(no_atm + ":4: fusion: atm and fusion go together"), std::string::npos)
      << e.out;
}

TEST_F(Cli, CheckConfigReportsAndValidatesTheImuNoiseScale) {
  const std::string dir = temp_dir("check_imu_scale");
  const std::string scaled =
      write_file(dir + "/scaled.yaml", "svio:\n  imu_noise_scale: {gyro_random_walk: 0.1}\n");
  const Result ok = run("check-config " + scaled + " --kind pipeline");
  ASSERT_EQ(ok.exit_code, 0) << ok.out;
  EXPECT_NE(ok.out.find("svio IMU noise model: calibration x 1 / 1 (gyro / accel noise), x 0.1 / "
                        "1 (gyro / accel random walk)"),
            std::string::npos)
      << ok.out;
  const std::string negative =
      write_file(dir + "/negative.yaml", "svio:\n  imu_noise_scale:\n    accel_noise: -2\n");
  const Result e = run("check-config " + negative + " --kind pipeline");
  EXPECT_EQ(e.exit_code, 1);
  EXPECT_EQ(count_lines(e.out), 1) << e.out;
  EXPECT_NE(e.out.find(negative + ":3: svio.imu_noise_scale.accel_noise: must be positive"),
            std::string::npos)
      << e.out;
  const std::string typo =
      write_file(dir + "/typo.yaml", "svio:\n  imu_noise_scale: {gyro_walk: 0.5}\n");
  const Result t = run("check-config " + typo + " --kind pipeline");
  EXPECT_EQ(t.exit_code, 1);
  EXPECT_NE(t.out.find("unknown key 'gyro_walk'"), std::string::npos) << t.out;
}

// An EuRoC/ASL folder's own calibration (mav0/*/sensor.yaml) checked like a
// Kalibr file; the stationary start's settings like any other section.
TEST_F(Cli, CheckConfigReadsAnEurocFolderAndTheInitialization) {
  const std::string micro = std::string(FMC_SHARED_DIR) + "/data/real/euroc_v101_micro";
  if (std::filesystem::exists(micro + "/mav0/cam0/sensor.yaml")) {
    const Result r = run("check-config " + micro + " --kind euroc");
    ASSERT_EQ(r.exit_code, 0) << r.out;
    EXPECT_NE(r.out.find("cam0: 752x480 pinhole fx 458.654 fy 457.296"), std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("imu: 200.0 Hz, gyro 0.00017"), std::string::npos) << r.out;
  }
  const std::string dir = temp_dir("check_euroc");
  const Result none = run("check-config " + dir + " --kind euroc");
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_EQ(count_lines(none.out), 1) << none.out;
  EXPECT_NE(none.out.find(dir + ": no mav0/cam0/sensor.yaml"), std::string::npos) << none.out;
  const std::string old_key =
      write_file(dir + "/p.yaml", "svio:\n  initialization: {window_s: 1, spread_factor: 3}\n");
  const Result e = run("check-config " + old_key);
  EXPECT_EQ(e.exit_code, 1);
  EXPECT_EQ(count_lines(e.out), 1) << e.out;
  EXPECT_NE(e.out.find(old_key + ":2: svio.initialization.spread_factor: unknown key"),
            std::string::npos)
      << e.out;
}

// A tiny lab run: every case at two stations, results and summary written.
TEST_F(Cli, LabWritesResultsAndSummary) {
  const std::string dir = temp_dir("lab");
  const std::string config =
      write_file(dir + "/lab.yaml", "camera: {camchain: " + std::string(FMC_SOURCE_DIR) +
                                        "/configs/sensors/d455_camchain.yaml}\n"
                                        "distances_m: [2]\nangles_deg: [20, 40]\nhold_s: 0.1\n");
  const Result r = run("lab " + config + " --out " + dir + " --no-plots --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("case3_below_case2"), std::string::npos) << r.out;
  std::ifstream csv(dir + "/lab_results.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("case,distance_m,angle_deg,err_x_m,err_y_m,std_x_m,std_y_m", 0), 0u)
      << header;
  int rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 8);  // 4 cases x 2 stations
  std::stringstream summary;
  summary << std::ifstream(dir + "/summary.json").rdbuf();
  EXPECT_NE(summary.str().find("\"joint\": {\"mean_ae_m\""), std::string::npos) << summary.str();
  // A wrong case name is one line naming the file and key.
  const std::string bad =
      write_file(dir + "/bad.yaml", "camera: {camchain: " + std::string(FMC_SOURCE_DIR) +
                                        "/configs/sensors/d455_camchain.yaml}\ncases: [stereo]\n");
  const Result e = run("lab " + bad + " --out " + dir);
  EXPECT_EQ(e.exit_code, 1);
  EXPECT_NE(e.out.find(bad + ":2: cases[0]: unknown estimator 'stereo'"), std::string::npos)
      << e.out;
  EXPECT_EQ(count_lines(e.out), 1) << e.out;
}

// SVIO alone on the first 6 s of a rendered flight (3 s still, the climb):
// trajectory, covariances, timing and metrics written, the error small.
TEST_F(Cli, SvioRunsOnASimulatedFlight) {
  const std::string dir = temp_dir("svio");
  const Result r =
      run("svio " + kPipeline + " --sim " + std::string(FMC_SOURCE_DIR) +
          "/configs/sim/zigzag_cloudy.yaml --duration 6 --out " + dir + " --quiet --imu-rate");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("APE (aligned at the first pose)"), std::string::npos) << r.out;
  // Frames after the 1 s stationary window; the first ~30 only warm the tracker.
  const Trajectory svio = read_tum(dir + "/svio.tum");
  EXPECT_GT(svio.size(), 120u);
  // IMU rate (200 Hz against 30 Hz frames), propagated between the frames: it
  // meets the next frame's estimate within the window's correction (mm).
  const Trajectory imu_rate = read_tum(dir + "/svio_imu.tum");
  EXPECT_GT(imu_rate.size(), 6 * svio.size());
  Pose at_last_frame;
  ASSERT_TRUE(interpolate_at(imu_rate, svio.back().t, &at_last_frame));
  EXPECT_LT((at_last_frame.p - svio.back().pose.p).norm(), 0.01);
  std::stringstream metrics;
  metrics << std::ifstream(dir + "/metrics.json").rdbuf();
  const std::string m = metrics.str();
  const auto rmse_at = m.find("\"rmse\": ");
  ASSERT_NE(rmse_at, std::string::npos) << m;
  // Still, then a 1 m climb: the window holds a few centimetres (measured ~1 cm).
  EXPECT_LT(std::stod(m.substr(rmse_at + 9)), 0.05) << m;
  std::stringstream timing;
  timing << std::ifstream(dir + "/timing.json").rdbuf();
  EXPECT_NE(timing.str().find("\"real_time_factor\""), std::string::npos);
  // Input that cannot be read is one line naming it.
  const Result e = run("svio " + kPipeline + " --data " + dir + "/missing --out " + dir);
  EXPECT_EQ(e.exit_code, 1);
  EXPECT_EQ(count_lines(e.out), 1) << e.out;
  EXPECT_NE(e.out.find(dir + "/missing"), std::string::npos) << e.out;
}

TEST_F(Cli, AFaultMidwayKeepsTheTrajectorySoFar) {
  const std::string dir = temp_dir("fault");
  // A covariance sidecar that stops halfway: the covariance policy fails there.
  std::ifstream full(*flight_ + "/odom.tum.cov");
  std::ofstream half(dir + "/odom.cov");
  std::string line;
  int lines = 0;
  while (std::getline(full, line) && lines < 3000) {
    half << line << "\n";
    ++lines;
  }
  half.close();
  const std::string config =
      std::string(FMC_SOURCE_DIR) + "/configs/pipelines/fmc_fusion_covariance.yaml";
  const Result r = run("fuse " + config + " --odom " + *flight_ + "/odom.tum --fixes " + *flight_ +
                       "/atm.tum --odom-cov " + dir + "/odom.cov --out " + dir + " --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find(dir + "/odom.cov: odometry covariance sidecar has no line for stamp"),
            std::string::npos)
      << r.out;
  const std::size_t kept = read_tum(dir + "/trajectory.tum").size();
  EXPECT_GT(kept, 2900u);
  EXPECT_LT(kept, 3001u);
  EXPECT_EQ(read_tum(dir + "/online.tum").size(), kept);
}

// Another sensor's readings from an EuRoC folder reach a plugin factor in
// the window by YAML alone: the real V1_01 stretch with a barometer's
// mav0/baro/data.csv (the ground truth's height above its first, at its 20 Hz), the
// altitude plugin listed in svio.window.factors. Inputs that carry no such
// readings, or a folder without the file, are one line naming the source.
TEST_F(Cli, ReadingsOfAnotherSensorReachAPluginFactorInTheWindow) {
  const std::string micro = std::string(FMC_SHARED_DIR) + "/data/real/euroc_v101_micro";
  if (!std::filesystem::exists(micro + "/mav0/cam0/data.csv"))
    GTEST_SKIP() << "real EuRoC folder absent (" << micro << ")";
  const std::string dir = temp_dir("baro");
  const std::string data = dir + "/flight";
  std::filesystem::create_directories(data + "/mav0/baro");
  for (const char* part : {"cam0", "cam1", "imu0", "state_groundtruth_estimate0"})
    std::filesystem::create_directory_symlink(micro + "/mav0/" + part, data + "/mav0/" + part);
  {
    std::ifstream truth(micro + "/mav0/state_groundtruth_estimate0/data.csv");
    std::ofstream baro(data + "/mav0/baro/data.csv");
    baro << "#timestamp [ns],height [m]\n";
    std::string line;
    std::optional<double> z0;
    while (std::getline(truth, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::stringstream fields(line);
      std::string t, x, y, z;
      std::getline(fields, t, ',');
      std::getline(fields, x, ',');
      std::getline(fields, y, ',');
      std::getline(fields, z, ',');
      if (!z0) z0 = std::stod(z);
      baro << t << "," << std::stod(z) - *z0 << "\n";
    }
  }
  const std::string pipeline =
      write_file(dir + "/pipeline.yaml",
                 "extends: " + std::string(FMC_SOURCE_DIR) + "/configs/pipelines/svio_only.yaml\n" +
                     "plugins: [" + FMC_PLUGIN_DIR + "/libfmc_altitude_factor.so]\n" +
                     "svio:\n  window:\n    factors:\n"
                     "      - {type: imu_preintegration}\n"
                     "      - {type: stereo_reprojection, camera: left, loss: {type: huber}}\n"
                     "      - {type: stereo_reprojection, camera: right, loss: {type: huber}}\n"
                     "      - {type: stereo_depth, loss: {type: huber}}\n"
                     "      - {type: marginalization_prior}\n"
                     "      - {type: altitude, source: baro, sigma: 0.05}\n");
  const Result r = run("svio " + pipeline + " --data " + data + " --out " + dir + "/out");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto at = r.out.find("other sensors' readings: ");
  ASSERT_NE(at, std::string::npos) << r.out;
  // Every keyframe after the start (7 in the 3.7 s after the stationary
  // second) has a reading within 25 ms.
  EXPECT_GE(std::stoi(r.out.substr(at + 25)), 6) << r.out;
  // A simulated flight carries no barometer.
  const Result sim = run("svio " + pipeline + " --sim " + std::string(FMC_SOURCE_DIR) +
                         "/configs/sim/demo.yaml --duration 2 --out " + dir + "/sim");
  EXPECT_EQ(sim.exit_code, 1);
  EXPECT_EQ(count_lines(sim.out), 1) << sim.out;
  EXPECT_NE(sim.out.find("source 'baro'"), std::string::npos) << sim.out;
  std::filesystem::remove(data + "/mav0/baro/data.csv");
  const Result missing = run("svio " + pipeline + " --data " + data + " --out " + dir + "/m");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_EQ(count_lines(missing.out), 1) << missing.out;
  EXPECT_NE(missing.out.find(data + "/mav0/baro/data.csv: missing"), std::string::npos)
      << missing.out;
}

TEST_F(Cli, FactorsListsBuiltinsAndPlugins) {
  const Result r =
      run(std::string("factors --plugin ") + FMC_PLUGIN_DIR + "/libfmc_altitude_factor.so");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const char* name :
       {"relative_pose", "absolute_pose", "altitude", "huber", "cauchy", "tukey", "trivial",
        "fixed", "covariance", "keys: name, source, weight, loss, sigma"}) {
    EXPECT_NE(r.out.find(name), std::string::npos) << name;
  }
}

TEST_F(Cli, CheckConfigReportsEachKind) {
  const std::string src = FMC_SOURCE_DIR;
  EXPECT_EQ(
      run("check-config " + src + "/configs/sensors/d455_camchain.yaml --kind camchain").exit_code,
      0);
  EXPECT_EQ(run("check-config " + src + "/configs/sensors/d455_imu.yaml --kind imu").exit_code, 0);
  EXPECT_EQ(run("check-config " + src + "/configs/maps/bridge_sim.yaml --kind tag_map").exit_code,
            0);
  EXPECT_EQ(run("check-config " + kPipeline).exit_code, 0);
  const Result verbose =
      run("check-config " + src + "/configs/sensors/d455_imu.yaml --kind imu --verbose");
  EXPECT_NE(verbose.out.find(
                "[config] " + src +
                "/configs/sensors/d455_imu.yaml: imu0.gyroscope_noise_density = 1.82007349e-3"),
            std::string::npos)
      << verbose.out;
  const Result wrong = run("check-config " + src + "/configs/sensors/d455_imu.yaml --kind tag_map");
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_EQ(count_lines(wrong.out), 1) << wrong.out;
}

}  // namespace
}  // namespace fmc
