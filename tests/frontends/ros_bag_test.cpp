#include "frontends/ros_bag.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "core/error.hpp"
#include "frontends/euroc_dataset.hpp"
#include "sim/flight_simulation.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

using test::error_of;

TEST(RosBag, SimulatedBagHoldsWhatTheEurocFolderHolds) {
  const SimulationConfig config = read_simulation_config(
      ConfigNode::load_file(std::string(FMC_SOURCE_DIR) + "/configs/sim/s_shape_sunny.yaml"));
  const std::string dir = test::temp_path("bag_flight");
  std::filesystem::remove_all(dir);
  write_simulated_flight(config, dir, 0.2, true, {}, {dir + "/flight.bag", "", "mcap"});
  const EurocLayout layout(dir);
  const auto imu_csv = read_euroc_imu(layout.imu_csv());
  const auto imu_bag = read_bag_imu(dir + "/flight.bag", "/imu0");
  ASSERT_EQ(imu_bag.size(), imu_csv.size());
  for (std::size_t k = 0; k < imu_bag.size(); ++k) {
    ASSERT_EQ(imu_bag[k].t, imu_csv[k].t);
    ASSERT_EQ(imu_bag[k].gyro, imu_csv[k].gyro);
    ASSERT_EQ(imu_bag[k].accel, imu_csv[k].accel);
  }
  for (int cam = 0; cam < 2; ++cam) {
    const auto images =
        read_bag_images(dir + "/flight.bag", "/cam" + std::to_string(cam) + "/image_raw");
    const auto list = read_euroc_image_list(layout.camera_csv(cam));
    ASSERT_EQ(images.size(), list.size());
    const cv::Mat png =
        cv::imread(layout.camera_dir(cam) + "/data/" + list[3].filename, cv::IMREAD_UNCHANGED);
    EXPECT_EQ(images[3].t, list[3].t);
    EXPECT_EQ(cv::norm(images[3].image, png, cv::NORM_L1), 0.0);
  }
  const auto gt = read_euroc_groundtruth(layout.groundtruth_csv());
  const Trajectory poses = read_bag_poses(dir + "/flight.bag", "/groundtruth");
  ASSERT_EQ(poses.size(), (gt.size() + 1) / 2);
  EXPECT_EQ(poses[1].t, gt[2].t);
  EXPECT_EQ(poses[1].pose.p, gt[2].T_world_body.p);
}

TEST(RosBag, ReadsTheRealExampleBag) {
  const std::string bag = std::string(FMC_SHARED_DIR) + "/data/real/evo/ROS_example.bag";
  if (!std::filesystem::exists(bag)) GTEST_SKIP() << bag << " absent";
  const auto topics = list_bag_topics(bag);
  ASSERT_GE(topics.size(), 3u);
  const Trajectory gt = read_bag_poses(bag, "groundtruth");
  const Trajectory orb = read_bag_poses(bag, "ORB-SLAM");
  EXPECT_GT(gt.size(), 100u);
  EXPECT_GT(orb.size(), 100u);
  EXPECT_NEAR(gt.front().pose.q.norm(), 1.0, 1e-6);
  EXPECT_NE(
      error_of([&] {
        read_bag_imu(bag, "groundtruth");
      }).find("topic 'groundtruth' carries geometry_msgs/PoseStamped, expected sensor_msgs/Imu"),
      std::string::npos);
  EXPECT_NE(error_of([&] { read_bag_poses(bag, "/nope"); }).find("no messages on topic '/nope'"),
            std::string::npos);
}

// Real IMU bags (imu_tools' samples: an AR.Drone, a Phidgets and a SparkFun
// Razor IMU; bz2-compressed chunks and uncompressed): every sensor_msgs/Imu
// message read, as many as the bag's index counts, in time order, with the
// specific force of a hand-turned device (the median |f| within 10 % of g:
// the unit and the decoding are right).
TEST(RosBag, ReadsTheRealImuBagsToTheEnd) {
  const std::string dir = std::string(FMC_SHARED_DIR) + "/data/real/ros1_imu";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " absent";
  struct Case {
    const char* file;
    const char* topic;
  };
  int bags = 0;
  for (const Case c : {Case{"ardrone_imu.bag", "/ardrone/imu"},
                       Case{"ardrone_imu_uncompressed_indigo_branch.bag", "/ardrone/imu"},
                       Case{"phidgets_imu_upside_down.bag", "/imu/data_raw"},
                       Case{"sparkfun_razor.bag", "/imu/data_raw"}}) {
    const std::string bag = dir + "/" + c.file;
    std::size_t indexed = 0;
    for (const std::string& line : list_bag_topics(bag)) {
      std::istringstream in(line);
      std::string topic, type;
      std::size_t count = 0;
      in >> topic >> type >> count;
      if (topic == c.topic) {
        EXPECT_EQ(type, "sensor_msgs/Imu") << c.file;
        indexed = count;
      }
    }
    const std::vector<ImuSample> imu = read_bag_imu(bag, c.topic);
    ASSERT_GT(indexed, 1000u) << c.file;
    EXPECT_EQ(imu.size(), indexed) << c.file;
    std::vector<double> magnitude;
    for (std::size_t k = 0; k < imu.size(); ++k) {
      if (k > 0) {
        EXPECT_GE(imu[k].t, imu[k - 1].t) << c.file << " message " << k;
      }
      EXPECT_TRUE(imu[k].accel.allFinite() && imu[k].gyro.allFinite()) << c.file;
      magnitude.push_back(imu[k].accel.norm());
    }
    std::nth_element(magnitude.begin(), magnitude.begin() + magnitude.size() / 2, magnitude.end());
    const double g = magnitude[magnitude.size() / 2];
    std::printf("%s: %zu messages over %.1f s, median |specific force| %.3f\n", c.file, imu.size(),
                ns_to_seconds(imu.back().t - imu.front().t), g);
    EXPECT_NEAR(g, 9.81, 0.981) << c.file;
    ++bags;
  }
  EXPECT_EQ(bags, 4);
}

TEST(RosBag, TruncatedBagIsAClearError) {
  const SimulationConfig config = read_simulation_config(
      ConfigNode::load_file(std::string(FMC_SOURCE_DIR) + "/configs/sim/zigzag_sunny.yaml"));
  const std::string dir = test::temp_path("bag_truncated");
  std::filesystem::remove_all(dir);
  write_simulated_flight(config, dir, 0.1, false, {}, {dir + "/flight.bag", "", "mcap"});
  const std::string truncated = dir + "/truncated.bag";
  std::filesystem::copy_file(dir + "/flight.bag", truncated);
  std::filesystem::resize_file(truncated, std::filesystem::file_size(truncated) / 2);
  const std::uintmax_t half = std::filesystem::file_size(truncated);
  const std::string message = error_of([&] { read_bag_imu(truncated, "/imu0"); });
  // Cut off: where the index should start, where the file ends, and the fix.
  EXPECT_EQ(message.rfind(truncated + ": truncated ROS1 bag (its index starts at byte ", 0), 0u)
      << message;
  EXPECT_NE(message.find("the file ends at byte " + std::to_string(half) + ")"), std::string::npos)
      << message;
  EXPECT_NE(message.find("rosbag reindex"), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  // Cut inside its bag header; not a bag at all; corrupt with its index in place.
  const std::string stub = dir + "/stub.bag";
  std::filesystem::copy_file(dir + "/flight.bag", stub);
  std::filesystem::resize_file(stub, 20);
  EXPECT_NE(error_of([&] { summarize_bag_topics(stub); }).find(": truncated ROS1 bag (20 bytes"),
            std::string::npos);
  const std::string text = dir + "/text.bag";
  std::ofstream(text) << "name,value\n1,2\n";
  EXPECT_NE(error_of([&] { read_bag_imu(text, "/imu0"); }).find(": not a ROS1 bag of format 2.0"),
            std::string::npos);
  EXPECT_NE(error_of([&] { read_bag_imu("/nonexistent.bag", "/imu0"); }).find("/nonexistent.bag: "),
            std::string::npos);
}

// The record lengths and index offsets rosbag would trust (a length of
// 4 GiB made it allocate 4 GiB; scripts/fuzz, fuzz_ros1_bag): each corrupt
// one is a one-line error naming the byte, before rosbag reads the bag.
TEST(RosBag, CorruptLengthsAndOffsetsAreClearErrorsBeforeRosbagReadsThem) {
  const std::string dir = test::temp_path("bag_corrupt");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string good = dir + "/good.bag";
  {
    RosBagWriter bag(good);
    for (int k = 0; k < 20; ++k) {
      ImuSample s;
      s.t = 1'000'000'000 + k * 5'000'000;
      s.accel = Eigen::Vector3d(0.0, 0.0, 9.81);
      bag.write_imu("/imu0", s, "imu0");
    }
    bag.close();
  }
  ASSERT_EQ(read_bag_imu(good, "/imu0").size(), 20u);
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto u32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(bytes[at + i]);
    return v;
  };
  // A record at `at`: u32 header length, header, u32 data length, data.
  const auto record_end = [&](std::size_t at) {
    const std::size_t data_length_at = at + 4 + u32(at);
    return data_length_at + 4 + u32(data_length_at);
  };
  const std::size_t chunk = record_end(13);  // after "#ROSBAG V2.0\n" and the bag header
  const std::size_t index_data = record_end(chunk);
  const std::size_t first_offset = index_data + 4 + u32(index_data) + 4 + 8;
  const auto corrupted = [&](const std::string& name, std::size_t at, std::uint32_t value) {
    std::string copy = bytes;
    for (int i = 0; i < 4; ++i) copy[at + i] = static_cast<char>((value >> (8 * i)) & 0xff);
    const std::string path = dir + "/" + name + ".bag";
    std::ofstream(path, std::ios::binary) << copy;
    return path;
  };
  const std::string huge_header = corrupted("huge_header", chunk, 0xffffffffu);
  const std::string message = error_of([&] { read_bag_imu(huge_header, "/imu0"); });
  EXPECT_EQ(
      message.rfind(huge_header + ": corrupt ROS1 bag at byte " + std::to_string(chunk) +
                        ": a record's header (4294967295 bytes) runs past the end of its file",
                    0),
      0u)
      << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  const std::string past_chunk = corrupted("past_chunk", first_offset, 0x7fffffffu);
  EXPECT_NE(error_of([&] { summarize_bag_topics(past_chunk); })
                .find(": corrupt ROS1 bag at byte " + std::to_string(first_offset - 8) +
                      ": an index entry at offset 2147483647, no message of its chunk"),
            std::string::npos)
      << error_of([&] { summarize_bag_topics(past_chunk); });
  const std::string inner = corrupted("inner", first_offset, u32(first_offset) + 1);
  EXPECT_NE(error_of([&] { list_bag_topics(inner); }).find("no message of its chunk"),
            std::string::npos);
}

}  // namespace
}  // namespace fmc
