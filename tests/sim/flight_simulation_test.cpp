#include "sim/flight_simulation.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "core/calibration.hpp"
#include "core/tag_map.hpp"
#include "frontends/euroc_dataset.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

SimulationConfig preset() {
  return read_simulation_config(
      ConfigNode::load_file(std::string(FMC_SOURCE_DIR) + "/configs/sim/zigzag_cloudy.yaml"));
}

std::string slurp(const std::string& path) {
  std::stringstream s;
  s << std::ifstream(path, std::ios::binary).rdbuf();
  return s.str();
}

TEST(FlightSimulation, WritesAnEurocFolderThatReadsBack) {
  const SimulationConfig config = preset();
  const std::string dir = test::temp_path("sim_flight");
  std::filesystem::remove_all(dir);
  const SimulationSummary summary = write_simulated_flight(config, dir, 0.4, true);
  EXPECT_EQ(summary.stereo_frames, 13u);  // 0 .. 0.4 s at 30 Hz
  EXPECT_EQ(summary.imu_samples, 81u);    // 0 .. 0.4 s at 200 Hz
  const EurocLayout layout(dir);
  const auto imu = read_euroc_imu(layout.imu_csv());
  const auto gt = read_euroc_groundtruth(layout.groundtruth_csv());
  ASSERT_EQ(imu.size(), 81u);
  ASSERT_EQ(gt.size(), 81u);
  // At rest before take-off: the accelerometer reads gravity (+ bias, noise)
  // along the IMU's -y (y points down), the ground truth is still.
  EXPECT_NEAR(imu.front().accel.y(), -9.81, 0.2);
  EXPECT_LT(gt.back().v_world.norm(), 1e-12);
  EXPECT_NEAR(gt.front().accel_bias.x(), 0.02, 1e-12);
  for (int cam = 0; cam < 2; ++cam) {
    const auto images = read_euroc_image_list(layout.camera_csv(cam));
    ASSERT_EQ(images.size(), 13u);
    const cv::Mat image =
        cv::imread(layout.camera_dir(cam) + "/data/" + images[5].filename, cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(image.empty());
    EXPECT_EQ(image.cols, 848);
    EXPECT_EQ(image.rows, 480);
    EXPECT_EQ(image.type(), CV_8UC1);
  }
  // Calibration and the tag map read back to the values simulated.
  const CameraChain chain = read_camchain_file(dir + "/camchain.yaml");
  ASSERT_EQ(chain.cameras.size(), 2u);
  EXPECT_EQ(chain.cameras[1].intrinsics, config.cameras.cameras[1].intrinsics);
  EXPECT_LT((chain.cameras[1].T_cam_imu.p - config.cameras.cameras[1].T_cam_imu.p).norm(), 1e-15);
  EXPECT_EQ(read_imu_calibration_file(dir + "/imu.yaml").gyroscope_noise_density,
            config.imu_calibration.gyroscope_noise_density);
  const TagMap map = read_tag_map_file(dir + "/tag_map.yaml");
  const BridgeWorld world = make_bridge_world(config.world);
  ASSERT_EQ(map.bundles.size(), world.mapped_tags.bundles.size());
  EXPECT_EQ(map.bundles[1].tags[2].id, world.mapped_tags.bundles[1].tags[2].id);
  EXPECT_LT(
      (map.bundles[1].T_world_bundle.p - world.mapped_tags.bundles[1].T_world_bundle.p).norm(),
      1e-15);
}

TEST(FlightSimulation, SameSeedSameBytesDifferentSeedDifferentData) {
  SimulationConfig config = preset();
  const std::string a = test::temp_path("sim_a"), b = test::temp_path("sim_b"),
                    c = test::temp_path("sim_c");
  for (const auto& d : {a, b, c}) std::filesystem::remove_all(d);
  write_simulated_flight(config, a, 0.1, true);
  write_simulated_flight(config, b, 0.1, true);
  config.seed = config.world.seed = config.imu.seed = 2;
  write_simulated_flight(config, c, 0.1, true);
  const std::string imu = "/mav0/imu0/data.csv";
  const std::string image =
      "/mav0/cam1/data/" + read_euroc_image_list(a + "/mav0/cam1/data.csv")[2].filename;
  EXPECT_EQ(slurp(a + imu), slurp(b + imu));
  EXPECT_EQ(slurp(a + image), slurp(b + image));
  EXPECT_NE(slurp(a + imu), slurp(c + imu));
  EXPECT_NE(slurp(a + image), slurp(c + image));
}

TEST(FlightSimulation, ConfigErrorsNameTheKey) {
  const std::string text = slurp(std::string(FMC_SOURCE_DIR) + "/configs/sim/zigzag_cloudy.yaml");
  std::string bad = text;
  bad.replace(bad.find("still_start_s: 3.0"), 18, "still_start_s: 1.0");
  try {
    read_simulation_config(
        ConfigNode::parse(bad, std::string(FMC_SOURCE_DIR) + "/configs/sim/x.yaml"));
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("flight.still_start_s: needs at least 2 s at rest"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace fmc

namespace fmc {
namespace {

TEST(FlightSimulation, FieldBridgePresetTagsThreePiersAndTraverses) {
  const SimulationConfig config = read_simulation_config(
      ConfigNode::load_file(std::string(FMC_SOURCE_DIR) + "/configs/sim/field_bridge_cloudy.yaml"));
  const BridgeWorld world = make_bridge_world(config.world);
  ASSERT_EQ(world.true_tags.bundles.size(), 4u);  // take-off + piers 1-3 of 7
  EXPECT_EQ(world.true_tags.bundles.back().name, "pier_3");
  const auto segments = flight_segments(config.pattern);
  double farthest = 0.0;
  for (const auto& s : segments) farthest = std::max(farthest, s.end.x());
  EXPECT_DOUBLE_EQ(farthest, 75.0);              // three spans
  EXPECT_LT(segments.back().end.norm(), 1e-12);  // back at the take-off point
}

}  // namespace
}  // namespace fmc
