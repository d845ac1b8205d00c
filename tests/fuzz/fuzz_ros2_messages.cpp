// libFuzzer target: CDR payloads of the ROS 2 messages we read
// (frontends/ros2_messages.hpp); the first byte picks the message type.
#include <cstddef>
#include <cstdint>

#include "core/error.hpp"
#include "frontends/ros2_messages.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t* payload = data + 1;
  const std::size_t n = size - 1;
  try {
    switch (data[0] % 4) {
      case 0:
        (void)fmc::ros2_image_to_mono8(fmc::decode_ros2_image(payload, n, "fuzz"), "fuzz");
        break;
      case 1:
        (void)fmc::ros2_compressed_image_to_mono8(
            fmc::decode_ros2_compressed_image(payload, n, "fuzz"), "fuzz");
        break;
      case 2:
        (void)fmc::decode_ros2_imu(payload, n, "fuzz");
        break;
      default:
        (void)fmc::decode_ros2_pose_stamped(payload, n, "fuzz");
        break;
    }
  } catch (const fmc::Error&) {
  }
  return 0;
}
