#include "frontends/euroc_dataset.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "core/so3.hpp"
#include "frontends/sensor_stream.hpp"
#include "sim/euroc_writer.hpp"
#include "sim/flight_path.hpp"
#include "sim/imu_simulator.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

const std::string kShared = FMC_SHARED_DIR;

using test::error_of;

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = test::temp_path(name);
  std::ofstream(path) << text;
  return path;
}

TEST(EurocDataset, ReadsRealEurocImuAndGroundTruth) {
  const std::string imu_path = kShared + "/data/real/euroc/V102_imu0.csv";
  const std::string gt_path = kShared + "/data/real/evo/V102_groundtruth.csv";
  if (!std::filesystem::exists(imu_path) || !std::filesystem::exists(gt_path)) {
    GTEST_SKIP() << "real EuRoC files absent (" << imu_path << ")";
  }
  const auto imu = read_euroc_imu(imu_path);
  ASSERT_EQ(imu.size(), 17100u);  // 17101 lines with the header
  EXPECT_EQ(imu.front().t, 1403715523912143104LL);
  EXPECT_DOUBLE_EQ(imu.front().gyro.y(), 0.019547687622336492);
  EXPECT_DOUBLE_EQ(imu.front().accel.x(), 9.2182509999999986);
  // 200 Hz.
  EXPECT_NEAR(ns_to_seconds(imu.back().t - imu.front().t) / (imu.size() - 1), 0.005, 1e-5);
  const auto gt = read_euroc_groundtruth(gt_path);
  ASSERT_GT(gt.size(), 1000u);
  EXPECT_EQ(gt.front().t, 1403715524907143168LL);
  EXPECT_DOUBLE_EQ(gt.front().T_world_body.p.x(), 0.515356);
  EXPECT_NEAR(gt.front().accel_bias.y(), 0.103464, 1e-12);
  // The mean specific force of a sensor near rest is ~ gravity.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < 200; ++k) mean += imu[k].accel;
  EXPECT_NEAR((mean / 200.0).norm(), 9.81, 0.3);
}

// A recording cut mid-flight: the real V1_01 folder without its first 2 s
// starts at the first event 2 s after the first one and counts the frames
// left (20 Hz: 95 - 40).
TEST(EurocDataset, SkippingTheStartDropsItsEventsAndFrames) {
  const std::string dir = kShared + "/data/real/euroc_v101_micro";
  if (!std::filesystem::exists(dir + "/mav0/cam0/data.csv"))
    GTEST_SKIP() << "real EuRoC folder absent (" << dir << ")";
  const auto whole = open_euroc_stream(dir);
  const TimeNs t0 = whole->next()->t();
  const auto cut = skip_start(open_euroc_stream(dir), 2.0);
  EXPECT_EQ(cut->stereo_frames(), 95u - 40u);
  const std::optional<SensorEvent> first = cut->next();
  ASSERT_TRUE(first.has_value());
  EXPECT_GE(first->t() - t0, 2'000'000'000LL);
  EXPECT_LT(first->t() - t0, 2'000'000'000LL + 5'000'001LL);  // the next IMU sample (200 Hz)
  std::size_t frames = 0;
  for (auto e = first; e; e = cut->next()) frames += e->kind == SensorEvent::Kind::kStereo;
  EXPECT_EQ(frames, 95u - 40u);
  EXPECT_EQ(skip_start(open_euroc_stream(dir), 0.0)->stereo_frames(), 95u) << "0 s: all of it";
}

// --duration on a recording: the events up to 2 s after the first one
// (20 Hz frames: the 41 at 0, 0.05, ..., 2.0 s at most), then the end; cut
// after its start is skipped, the two keep what lies between.
TEST(EurocDataset, KeepingTheFirstSecondsEndsTheStreamThere) {
  const std::string dir = kShared + "/data/real/euroc_v101_micro";
  if (!std::filesystem::exists(dir + "/mav0/cam0/data.csv"))
    GTEST_SKIP() << "real EuRoC folder absent (" << dir << ")";
  const TimeNs t0 = open_euroc_stream(dir)->next()->t();
  const auto cut = keep_first(open_euroc_stream(dir), 2.0);
  std::size_t frames = 0;
  TimeNs last = t0;
  while (const auto e = cut->next()) {
    frames += e->kind == SensorEvent::Kind::kStereo;
    last = e->t();
  }
  EXPECT_LE(last - t0, 2'000'000'000LL);
  EXPECT_GT(last - t0, 2'000'000'000LL - 5'000'001LL);  // the last IMU sample in (200 Hz)
  EXPECT_GE(frames, 40u);
  EXPECT_LE(frames, 41u);
  EXPECT_FALSE(cut->next().has_value()) << "ended for good";
  std::size_t between = 0;
  const auto middle = skip_start(keep_first(open_euroc_stream(dir), 3.0), 1.0);
  while (const auto e = middle->next()) between += e->kind == SensorEvent::Kind::kStereo;
  EXPECT_GE(between, 40u);
  EXPECT_LE(between, 41u);
  std::size_t all = 0;
  const auto whole = keep_first(open_euroc_stream(dir), 0.0);
  while (const auto e = whole->next()) all += e->kind == SensorEvent::Kind::kStereo;
  EXPECT_EQ(all, 95u) << "0 s: all of it";
}

// Another sensor's CSV: its values per line as the first line has them,
// stamps increasing; bad lines name the file and the line.
TEST(EurocDataset, ReadingsOfAnotherSensorAreCheckedLineByLine) {
  const std::string good = write_temp("baro.csv", "#t,h\n10,1.5\n20,1.25\n");
  const std::vector<SourceMeasurement> m = read_euroc_measurements(good, "baro");
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[1].source, "baro");
  EXPECT_EQ(m[1].t, 20);
  EXPECT_EQ(m[1].values, std::vector<double>{1.25});
  const std::string widths = write_temp("baro_widths.csv", "10,1.5\n20,1.25,3\n");
  EXPECT_EQ(error_of([&] { read_euroc_measurements(widths, "baro"); }),
            widths + ":2: has 2 values, the first line 1");
  const std::string nan = write_temp("baro_nan.csv", "10,1.5\n20,nan\n");
  EXPECT_EQ(error_of([&] { read_euroc_measurements(nan, "baro"); }),
            nan + ":2: non-finite value for value 1");
  const std::string back = write_temp("baro_back.csv", "20,1.5\n10,1.25\n");
  EXPECT_NE(error_of([&] { read_euroc_measurements(back, "baro"); }).find(back + ":2:"),
            std::string::npos);
}

TEST(EurocDataset, BadLinesNameFileAndLine) {
  const std::string nan = write_temp("imu_nan.csv", "#t,...\n1,0,0,0,0,0,9.8\n2,0,nan,0,0,0,9.8\n");
  EXPECT_EQ(error_of([&] { read_euroc_imu(nan); }), nan + ":3: non-finite value for w_y");
  const std::string back = write_temp("imu_back.csv", "2,0,0,0,0,0,9.8\n1,0,0,0,0,0,9.8\n");
  EXPECT_NE(error_of([&] {
              read_euroc_imu(back);
            }).find(back + ":2: timestamp 1 ns is not after the previous one"),
            std::string::npos);
  const std::string short_line = write_temp("imu_short.csv", "1,0,0,0\n");
  EXPECT_NE(
      error_of([&] { read_euroc_imu(short_line); }).find(short_line + ":1: expected 7 values"),
      std::string::npos);
  const std::string gt = write_temp("gt_short.csv", "1,0,0,0,1,0,0,0\n");
  EXPECT_NE(error_of([&] { read_euroc_groundtruth(gt); }).find(gt + ":1: expected 17 values"),
            std::string::npos);
}

// A folder with no IMU samples or no images is an error naming the list; a
// frame of one camera without the other's is skipped and counted.
TEST(EurocDataset, EmptyListsAreErrorsAndUnpairedFramesAreCounted) {
  const EurocLayout layout(test::temp_path("euroc_lists"));
  const std::vector<ImuSample> samples = {{1, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 9.8)},
                                          {2, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 9.8)}};
  const std::vector<ImageEntry> three = {{1, "1.png"}, {2, "2.png"}, {3, "3.png"}};
  write_euroc_imu(layout.imu_csv(), {});
  write_euroc_image_list(layout.camera_csv(0), three);
  write_euroc_image_list(layout.camera_csv(1), three);
  EXPECT_EQ(error_of([&] { open_euroc_stream(layout.root()); }),
            layout.imu_csv() + ": no IMU samples (empty or header only)");
  write_euroc_imu(layout.imu_csv(), samples);
  write_euroc_image_list(layout.camera_csv(0), {});
  EXPECT_EQ(error_of([&] { open_euroc_stream(layout.root()); }),
            layout.camera_csv(0) + ": no images (empty or header only)");
  write_euroc_image_list(layout.camera_csv(0), three);
  write_euroc_image_list(layout.camera_csv(1), {three[0], three[2]});
  ::testing::internal::CaptureStderr();
  const auto stream = open_euroc_stream(layout.root());
  const std::string warning = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(stream->stereo_frames(), 2u);
  EXPECT_NE(warning.find("1 of 3 cam0 and 0 of 2 cam1 images have no image of the other camera"),
            std::string::npos)
      << warning;
}

TEST(EurocDataset, SimulatedFlightRoundTripsExactly) {
  FlightPattern pattern;
  const FlightPath path(flight_segments(pattern), Pose(), FlightDynamics{});
  ImuSimulationConfig config;
  config.noise = paper_imu_noise();
  const SimulatedImu imu = simulate_imu(path, config);
  std::vector<GroundTruthState> states;
  for (std::size_t k = 0; k < imu.samples.size(); k += 10) {
    const KinematicState s = path.state(ns_to_seconds(imu.samples[k].t));
    states.push_back({imu.samples[k].t, s.T_world_body, s.v_world, imu.biases[k].gyro_bias,
                      imu.biases[k].accel_bias});
  }
  const EurocLayout layout(test::temp_path("euroc_rt"));
  write_euroc_imu(layout.imu_csv(), imu.samples);
  write_euroc_groundtruth(layout.groundtruth_csv(), states);
  const auto imu_back = read_euroc_imu(layout.imu_csv());
  const auto gt_back = read_euroc_groundtruth(layout.groundtruth_csv());
  ASSERT_EQ(imu_back.size(), imu.samples.size());
  ASSERT_EQ(gt_back.size(), states.size());
  for (std::size_t k = 0; k < imu_back.size(); ++k) {
    ASSERT_EQ(imu_back[k].t, imu.samples[k].t);
    ASSERT_EQ(imu_back[k].gyro, imu.samples[k].gyro);  // exact: 17 significant digits
    ASSERT_EQ(imu_back[k].accel, imu.samples[k].accel);
  }
  for (std::size_t k = 0; k < gt_back.size(); ++k) {
    ASSERT_EQ(gt_back[k].T_world_body.p, states[k].T_world_body.p);
    ASSERT_LT(gt_back[k].T_world_body.q.angularDistance(states[k].T_world_body.q), 1e-15);
    ASSERT_EQ(gt_back[k].v_world, states[k].v_world);
    ASSERT_EQ(gt_back[k].accel_bias, states[k].accel_bias);
  }
}

}  // namespace
}  // namespace fmc
