// libFuzzer target: ROS1 bags (frontends/ros_bag.hpp through Debian's
// rosbag_storage): the topic summary, every topic read by its type, then the
// bag as a sensor stream on its first two image topics and its IMU topic.
#include <cstddef>
#include <cstdint>
#include <string>

#include "frontends/ros_bag.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using fmc::fuzz::allow_input_errors;
  const std::string path = fmc::fuzz::as_file(data, size, ".bag");
  std::vector<fmc::BagTopicSummary> topics;
  allow_input_errors([&] { topics = fmc::summarize_bag_topics(path); });
  allow_input_errors([&] { (void)fmc::list_bag_topics(path); });
  fmc::fuzz::StreamTopics stream;
  for (const fmc::BagTopicSummary& topic : topics) {
    const bool image =
        topic.type == "sensor_msgs/Image" || topic.type == "sensor_msgs/CompressedImage";
    stream.add(topic.name, image, topic.type == "sensor_msgs/Imu");
    if (topic.type == "sensor_msgs/Imu")
      allow_input_errors([&] { (void)fmc::read_bag_imu(path, topic.name); });
    else if (topic.type == "geometry_msgs/PoseStamped")
      allow_input_errors([&] { (void)fmc::read_bag_poses(path, topic.name); });
    else if (image)
      allow_input_errors([&] { (void)fmc::read_bag_images(path, topic.name); });
  }
  stream.read_stream([&](const fmc::BagTopics& t) { return fmc::open_bag_stream(path, t); });
  return 0;
}
