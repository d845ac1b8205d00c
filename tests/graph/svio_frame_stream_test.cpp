// SVIO's account of the camera stream (SvioOdometry::frame_stream_counts):
// a frame whose stamp repeats or goes back is skipped and counted, and gaps
// in the stream are counted with the frames they miss, as the fault injector
// made them (sim/fault_injection.hpp).
#include <gtest/gtest.h>

#include "core/config.hpp"
#include "factors/registries.hpp"
#include "graph/svio/svio_odometry.hpp"
#include "sim/fault_injection.hpp"
#include "tests/support/synthetic_stream.hpp"

namespace fmc {
namespace {

TEST(SvioFrameStream, SkipsRepeatedAndLateFramesAndCountsGaps) {
  const std::string source = FMC_SOURCE_DIR;
  const CameraChain cameras = read_camchain_file(source + "/configs/sensors/d455_camchain.yaml");
  const ImuCalibration imu = read_imu_calibration_file(source + "/configs/sensors/d455_imu.yaml");
  const ConfigNode pipeline = ConfigNode::load_file(source + "/configs/pipelines/fmc_svil.yaml");
  const auto registries = make_registries();
  SvioOdometry odometry(read_svio_settings(pipeline["svio"], *registries, 1), cameras, imu,
                        *registries);
  // Faults after the first 31 intervals (the camera period's estimate).
  const FaultPlan plan = read_fault_plan(
      ConfigNode::parse("- {type: frame_drops, start_s: 2, duration_s: 0.5, probability: 1}\n"
                        "- {type: duplicate_frames, start_s: 3, duration_s: 1, probability: 0.2}\n"
                        "- {type: out_of_order_frames, start_s: 4.2, duration_s: 1, "
                        "probability: 0.2}\n",
                        "faults.yaml"),
      3);
  FaultInjectingStream stream(std::make_unique<test::SyntheticStream>(6.0, cameras.cameras[0].width,
                                                                      cameras.cameras[0].height),
                              plan, FaultScene{});
  while (auto event = stream.next()) odometry.process(*event);
  const FaultCounts& injected = stream.counts();
  const SvioOdometry::FrameStreamCounts& seen = odometry.frame_stream_counts();
  ASSERT_EQ(injected.frames_dropped, 15);
  ASSERT_GT(injected.frames_duplicated, 0);
  ASSERT_GT(injected.frames_reordered, 0);
  EXPECT_EQ(seen.repeated, injected.frames_duplicated);
  EXPECT_EQ(seen.out_of_order, injected.frames_reordered);
  // The burst is one gap of 15 frames; each late frame (skipped) leaves a gap
  // of one behind the frame that overtook it.
  EXPECT_EQ(seen.gaps, 1 + injected.frames_reordered);
  EXPECT_EQ(seen.missing, 15 + injected.frames_reordered);
}

}  // namespace
}  // namespace fmc
