// Writes the seed bags of fuzz_ros1_bag and fuzz_ros2_bag (scripts/fuzz):
// small flights of both sensor streams (three 8x6 stereo frames, IMU at
// 200 Hz, poses), the ROS1 one also with bz2 and lz4 chunks, and the first
// 30 IMU samples of each ROS1 bag named after OUT_DIR (its first
// sensor_msgs/Imu topic; a bag without one is passed over).
//   fuzz_bag_seeds OUT_DIR [ROS1_BAG]...
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <cstdio>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "frontends/ros_bag.hpp"
#include "frontends/rosbag2_writer.hpp"

namespace {

constexpr fmc::TimeNs kStart = 1'000'000'000;

void write_small_flight(fmc::SensorBagWriter& bag) {
  for (int k = 0; k < 3; ++k) {
    const fmc::TimeNs t = kStart + k * 50'000'000;
    for (int i = 0; i < 10; ++i) {
      fmc::ImuSample s;
      s.t = t + i * 5'000'000;
      s.accel = Eigen::Vector3d(0.1 * i, 0.0, 9.81);
      s.gyro = Eigen::Vector3d(0.0, 0.01 * k, 0.0);
      bag.write_imu("/imu0", s, "imu0");
    }
    cv::Mat image(6, 8, CV_8UC1);
    cv::randu(image, 0, 255);
    bag.write_image("/cam0/image_raw", t, image, "cam0");
    bag.write_image("/cam1/image_raw", t, image, "cam1");
    bag.write_pose("/groundtruth", t, fmc::Pose(), "world");
  }
  bag.close();
}

void recompress(const std::string& from, const std::string& to,
                rosbag::compression::CompressionType type) {
  rosbag::Bag in(from, rosbag::bagmode::Read);
  rosbag::Bag out(to, rosbag::bagmode::Write);
  out.setCompression(type);
  for (const rosbag::MessageInstance& m : rosbag::View(in))
    out.write(m.getTopic(), m.getTime(), m, m.getConnectionHeader());
  out.close();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: fuzz_bag_seeds OUT_DIR [ROS1_BAG]...\n");
    return 2;
  }
  try {
    const std::string out = argv[1];
    std::filesystem::create_directories(out);
    const std::string flight = out + "/flight.bag";
    {
      fmc::RosBagWriter bag(flight);
      write_small_flight(bag);
    }
    recompress(flight, out + "/flight_bz2.bag", rosbag::compression::BZ2);
    recompress(flight, out + "/flight_lz4.bag", rosbag::compression::LZ4);
    std::filesystem::remove_all(out + "/fuzz");
    {
      fmc::Ros2BagWriter bag(out + "/fuzz", "sqlite3");
      write_small_flight(bag);
    }
    for (int i = 2; i < argc; ++i) {
      for (const fmc::BagTopicSummary& topic : fmc::summarize_bag_topics(argv[i])) {
        if (topic.type != "sensor_msgs/Imu") continue;
        std::vector<fmc::ImuSample> imu = fmc::read_bag_imu(argv[i], topic.name);
        if (imu.size() > 30) imu.resize(30);
        fmc::RosBagWriter bag(out + "/imu_" + std::filesystem::path(argv[i]).stem().string() +
                              ".bag");
        for (const fmc::ImuSample& s : imu) bag.write_imu(topic.name, s, "imu");
        bag.close();
        break;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_bag_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
