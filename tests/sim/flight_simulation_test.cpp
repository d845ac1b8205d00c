#include "sim/flight_simulation.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "core/calibration.hpp"
#include "core/camera_model.hpp"
#include "core/tag_map.hpp"
#include "frontends/euroc_dataset.hpp"
#include "frontends/sensor_stream.hpp"
#include "sim/simulated_stream.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/read_file.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

SimulationConfig preset() {
  return read_simulation_config(
      ConfigNode::load_file(std::string(FMC_SOURCE_DIR) + "/configs/sim/zigzag_cloudy.yaml"));
}

std::vector<SensorEvent> drain(SensorStream& stream) {
  std::vector<SensorEvent> events;
  while (auto e = stream.next()) events.push_back(std::move(*e));
  return events;
}

// The streamed simulator and the EuRoC folder written from the same config
// are the same flight: the same events in the same order, the same pixels.
TEST(FlightSimulation, StreamedFlightEqualsTheWrittenFolder) {
  const SimulationConfig config = preset();
  const std::string dir = test::temp_path("sim_stream");
  std::filesystem::remove_all(dir);
  write_simulated_flight(config, dir, 0.2, true);
  SimulatedFlightStream simulated(std::make_shared<const SimulatedFlight>(config, 0.2), "sim");
  const auto euroc_stream = open_euroc_stream(dir, 848, 480);
  EXPECT_EQ(simulated.stereo_frames(), 7u);
  EXPECT_EQ(euroc_stream->stereo_frames(), 7u);
  const auto a = drain(simulated), b = drain(*euroc_stream);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), 41u + 7u);  // 0 .. 0.2 s: 41 IMU samples, 7 stereo frames
  TimeNs previous = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].kind, b[k].kind) << k;
    ASSERT_EQ(a[k].t(), b[k].t()) << k;
    EXPECT_GE(a[k].t(), previous);
    previous = a[k].t();
    if (a[k].kind == SensorEvent::Kind::kImu) {
      EXPECT_LT((a[k].imu.gyro - b[k].imu.gyro).norm(), 1e-12);  // CSV keeps 17 digits
      EXPECT_LT((a[k].imu.accel - b[k].imu.accel).norm(), 1e-12);
    } else {
      EXPECT_EQ(cv::norm(a[k].stereo.left, b[k].stereo.left, cv::NORM_INF), 0.0) << k;
      EXPECT_EQ(cv::norm(a[k].stereo.right, b[k].stereo.right, cv::NORM_INF), 0.0) << k;
    }
  }
  // A frame of the wrong size and a missing image name the file.
  const auto small = open_euroc_stream(dir, 640, 480);
  EXPECT_NE(test::error_of([&] { drain(*small); }).find("is 848x480, the calibration says 640x480"),
            std::string::npos);
  const auto images = read_euroc_image_list(EurocLayout(dir).camera_csv(1));
  const std::string missing = EurocLayout(dir).camera_dir(1) + "/data/" + images[3].filename;
  std::filesystem::remove(missing);
  const auto gap = open_euroc_stream(dir);
  EXPECT_EQ(test::error_of([&] { drain(*gap); }), missing + ": missing image");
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
  EXPECT_EQ(test::read_file(a + imu), test::read_file(b + imu));
  EXPECT_EQ(test::read_file(a + image), test::read_file(b + image));
  EXPECT_NE(test::read_file(a + imu), test::read_file(c + imu));
  EXPECT_NE(test::read_file(a + image), test::read_file(c + image));
}

TEST(FlightSimulation, ConfigErrorsNameTheKey) {
  const std::string text =
      test::read_file(std::string(FMC_SOURCE_DIR) + "/configs/sim/zigzag_cloudy.yaml");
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

// Sec. 4.2: the bundle in front of the take-off point gives the global
// reference; landing where it took off, facing the way it took off, the drone
// sees it again (the end fix the global graph smooths the return leg with).
TEST(FlightSimulation, LandsFacingTheTakeoffBundle) {
  const auto takeoff_corners_in_view = [](const SimulatedFlight& flight, std::size_t frame) {
    const CameraModel camera(flight.config().cameras.cameras[0]);
    const Pose T_cam_world = flight.camera_pose(frame, 0).inverse();
    const TagBundle& bundle = flight.world().true_tags.bundles.front();
    int in_view = 0, corners = 0;
    for (const TagInBundle& tag : bundle.tags) {
      for (const auto& [u, v] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
        const Eigen::Vector3d p_tag(0.5 * u * tag.size_m, 0.5 * v * tag.size_m, 0.0);
        const Eigen::Vector3d p_cam =
            T_cam_world * (bundle.T_world_bundle * (tag.T_bundle_tag * p_tag));
        const auto pixel = camera.project(p_cam);
        ++corners;
        if (pixel && pixel->x() >= 0 && pixel->y() >= 0 && pixel->x() < camera.width() - 1 &&
            pixel->y() < camera.height() - 1)
          ++in_view;
      }
    }
    return std::pair{in_view, corners};
  };
  SimulationConfig config = preset();
  const SimulatedFlight facing(config, 0.0);
  ASSERT_EQ(facing.world().true_tags.bundles.front().name, "takeoff");
  const auto [start_seen, corners] = takeoff_corners_in_view(facing, 0);
  EXPECT_EQ(start_seen, corners) << "the take-off view";
  const auto [end_seen, end_corners] = takeoff_corners_in_view(facing, facing.frames() - 1);
  EXPECT_EQ(end_seen, end_corners) << "landed facing the take-off heading";
  config.dynamics.land_facing_takeoff = false;
  const SimulatedFlight away(config, 0.0);
  EXPECT_EQ(takeoff_corners_in_view(away, away.frames() - 1).first, 0)
      << "landed facing the way home, the bundle behind";
}

// The path length is what the simulated stretch flies: a part of the flight
// (--duration) reports its own, and the whole flight the planned segments'.
TEST(FlightSimulation, PathLengthIsTheStretchFlown) {
  const SimulationConfig config = preset();
  const SimulatedFlight whole(config, 0.0);
  double planned = 0.0;
  for (const auto& segment : flight_segments(config.pattern)) planned += segment.length();
  // Sampled at the IMU's 200 Hz, the polyline cuts the turns' arcs a little.
  EXPECT_NEAR(whole.path_length_m(), planned, 0.01 * planned);
  const SimulatedFlight start(config, 20.0);
  EXPECT_GT(start.path_length_m(), 0.0);
  EXPECT_LT(start.path_length_m(), 0.2 * whole.path_length_m());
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
  // Table 7: flight distances 198.6-307.4 m, average speeds 0.46-0.65 m/s.
  double length = 0.0;
  for (const auto& s : segments) length += s.length();
  EXPECT_GT(length, 198.6);
  EXPECT_LT(length, 307.4);
  const FlightPath path(segments, Pose(), config.dynamics);
  const double average_speed = length / path.duration_s();
  std::printf("field flight: %.1f m in %.0f s, %.2f m/s on average\n", length, path.duration_s(),
              average_speed);
  EXPECT_GT(average_speed, 0.4);
  EXPECT_LT(average_speed, 0.8);
}

}  // namespace
}  // namespace fmc
