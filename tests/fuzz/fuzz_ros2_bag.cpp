// libFuzzer target: ROS 2 bags in sqlite3 (frontends/rosbag2.hpp): the first
// byte picks a bare .db3 (0) or a bag directory (1: the rest is
// metadata.yaml, a NUL, then the .db3 it names as "fuzz_0.db3"); then the
// topics, every message, and the bag as a sensor stream on its first two
// image topics and its IMU topic.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "frontends/ros2_bag_stream.hpp"
#include "frontends/rosbag2.hpp"
#include "tests/fuzz/fuzz_input.hpp"

namespace {

// The input as a bag directory of this process (see the file comment).
std::string as_bag_directory(const std::uint8_t* data, std::size_t size) {
  const std::string root =
      "/tmp/fmc_fuzz_" + std::to_string(static_cast<long>(::getpid())) + "_bag";
  fmc::fuzz::scratch_files().add(root);
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root);
  const auto* end = data + size;
  const auto* nul = std::find(data, end, std::uint8_t{0});
  fmc::fuzz::write_or_abort(root + "/metadata.yaml", data, static_cast<std::size_t>(nul - data));
  if (nul != end)
    fmc::fuzz::write_or_abort(root + "/fuzz_0.db3", nul + 1,
                              static_cast<std::size_t>(end - nul - 1));
  return root;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string path = data[0] % 2 == 0 ? fmc::fuzz::as_file(data + 1, size - 1, ".db3")
                                            : as_bag_directory(data + 1, size - 1);
  using fmc::fuzz::allow_input_errors;
  fmc::fuzz::StreamTopics stream;
  allow_input_errors([&] {
    fmc::Ros2BagReader reader(path);
    for (const fmc::Ros2Topic& topic : reader.topics()) {
      stream.add(
          topic.name,
          topic.type == "sensor_msgs/msg/Image" || topic.type == "sensor_msgs/msg/CompressedImage",
          topic.type == "sensor_msgs/msg/Imu");
    }
    std::size_t bytes = 0;
    reader.messages([&](const fmc::Ros2Message& m) { bytes += m.size; });
  });
  allow_input_errors([&] { (void)fmc::read_ros2_bag_poses(path, "/groundtruth"); });
  stream.read_stream([&](const fmc::BagTopics& t) { return fmc::open_ros2_bag_stream(path, t); });
  return 0;
}
