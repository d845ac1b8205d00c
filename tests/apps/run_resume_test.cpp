// What `run --resume` reads back from a stopped run's folder: the last frame
// that svio.tum, svio.cov and frames.csv all hold whole, the state there, the
// warm start before it (never before a restart), and each file cut back.
#include "apps/run_resume.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "apps/svio_log.hpp"
#include "core/trajectory_io.hpp"
#include "tests/support/cli_runner.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/read_file.hpp"

namespace fmc {
namespace {

// Ten frames 0.5 s apart from 1 s on, as `run` writes them (the window
// restarted at the fourth, with a reason holding a comma), then stopped: the
// last svio.tum line cut short and svio.cov one frame behind.
std::string stopped_run() {
  const std::string dir = test::fresh_temp_dir("run_resume");
  {
    TumWriter svio(dir + "/svio.tum");
    std::ofstream cov(dir + "/svio.cov");
    SvioFrameLog frames(dir + "/frames.csv");
    for (int i = 0; i < 10; ++i) {
      SvioEstimate e;
      e.t = seconds_to_ns(1.0 + 0.5 * i);
      e.state.T_IR_imu.p = Eigen::Vector3d(0.1 * i, 0.0, 0.0);
      e.state.v_IR = Eigen::Vector3d(0.2, 0.01 * i, 0.0);
      e.state.accel_bias = Eigen::Vector3d(0.001 * i, 0.0, 0.0);
      e.state.gyro_bias = Eigen::Vector3d(0.0, 0.0001 * i, 0.0);
      e.reinitialized = i == 3;
      e.health.health = i == 3 ? SvioHealth::kDiverged : SvioHealth::kOk;
      e.health.reason = i == 3 ? "vision lost, the IMU carries it" : "";
      svio.write(e.t, e.state.T_IR_imu);
      if (i < 9) write_covariance_line(cov, e.t, Matrix6d::Identity());
      frames.write(e);
    }
  }
  std::ofstream(dir + "/svio.tum", std::ios::app) << "5.500000000 0.9 0.0";
  return dir;
}

TEST(RunResume, GoesOnFromTheLastFrameEveryFileHoldsWhole) {
  const std::string dir = stopped_run();
  EXPECT_EQ(resume_stamp(dir), seconds_to_ns(5.0));  // frame 8: svio.cov's last
  const RunResumePoint point = cut_back_for_resume(dir, 3.0);
  EXPECT_EQ(point.state.t, seconds_to_ns(5.0));
  EXPECT_NEAR(point.state.T_IR_imu.p.x(), 0.8, 1e-9);
  EXPECT_NEAR(point.state.v_IR.y(), 0.08, 1e-9);
  EXPECT_NEAR(point.state.accel_bias.x(), 0.008, 1e-9);
  EXPECT_NEAR(point.state.gyro_bias.y(), 0.0008, 1e-9);
  // 3 s before is frame 2, but the window began again at frame 3.
  EXPECT_EQ(point.warm_start.t, seconds_to_ns(2.5));
  EXPECT_NEAR(point.warm_start.T_IR_imu.p.x(), 0.3, 1e-9);
  ASSERT_EQ(point.frames.size(), 9u);
  EXPECT_EQ(point.frames[3].health.health, SvioHealth::kDiverged);
  EXPECT_TRUE(point.frames[3].reinitialized);
  EXPECT_EQ(point.logged.restarts, std::set<TimeNs>{seconds_to_ns(2.5)});
  EXPECT_EQ(point.logged.odometry.size(), 9u);
  EXPECT_FALSE(point.logged.fixes.size());  // no ATM: SVIO alone
  // Each file cut back to frame 8, whole lines only.
  EXPECT_EQ(test::count_lines(test::read_file(dir + "/svio.tum")), 9);
  EXPECT_EQ(test::count_lines(test::read_file(dir + "/frames.csv")), 10);  // + the header
  const std::string svio = test::read_file(dir + "/svio.tum");
  EXPECT_EQ(svio.back(), '\n');
  EXPECT_EQ(read_tum(dir + "/svio.tum").back().t, seconds_to_ns(5.0));
  // Nothing to go on from: said, naming the file.
  std::ofstream(dir + "/svio.cov", std::ios::trunc) << "1.0 1 2";
  EXPECT_EQ(test::error_of([&] { resume_stamp(dir); }),
            dir + "/svio.cov: no complete frame to resume from (start the run again)");
  std::filesystem::remove_all(dir);
}

TEST(RunResume, TheSameRunIsThePipelinesValuesAndInputNotTheCommandLine) {
  const std::string logged =
      "run: {git_revision: abc, command: fmc-svil run p.yaml --out A, input: sim:a.yaml, "
      "duration_s: 0}\nsvio: {window: {keyframes: 10}}\n";
  EXPECT_EQ(resolved_config_difference(
                logged,
                "run: {git_revision: def, command: fmc-svil run p.yaml --resume A, input: "
                "sim:a.yaml, duration_s: 0}\nsvio: {window: {keyframes: 10}}\n"),
            "");
  EXPECT_EQ(resolved_config_difference(
                logged,
                "run: {git_revision: abc, command: x, input: sim:a.yaml, duration_s: 20}\n"
                "svio: {window: {keyframes: 10}}\n"),
            "run");
  EXPECT_EQ(resolved_config_difference(
                logged,
                "run: {git_revision: abc, command: x, input: sim:a.yaml, duration_s: 0}\n"
                "svio: {window: {keyframes: 12}}\n"),
            "svio");
}

}  // namespace
}  // namespace fmc
