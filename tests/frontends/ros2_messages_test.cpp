// CDR decoding of sensor_msgs Image, CompressedImage and Imu: every decoded
// message of the real bags' oracles (`_oracle/*.sensor_decoded.json`: header,
// fields, pixel bytes' length and CRC, bytes consumed) read from the bags;
// encode -> decode round trips; big-endian CDR; and every cut of a payload
// a one-line error naming the field.
#include "frontends/ros2_messages.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/crc32.hpp"
#include "core/error.hpp"
#include "frontends/rosbag2.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/json.hpp"
#include "tests/support/read_file.hpp"

namespace fmc {
namespace {

namespace fs = std::filesystem;
using test::Json;

const fs::path kRos2 = fs::path(FMC_SHARED_DIR) / "data/real/ros2";

std::string hex8(const std::uint8_t* p, std::size_t n) {
  static const char* d = "0123456789abcdef";
  std::string s;
  for (std::size_t i = 0; i < std::min<std::size_t>(n, 8); ++i) s += {d[p[i] >> 4], d[p[i] & 15]};
  return s;
}

double number(const Json& j) { return std::stod(j.text); }

void expect_doubles(const Json& expected, const double* got, std::size_t n, const char* what) {
  ASSERT_EQ(expected.array.size(), n) << what;
  for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(got[i], number(expected.array[i])) << what << i;
}

TEST(Ros2Messages, DecodeTheRealBagsAsTheirOracles) {
  std::vector<fs::path> oracles;
  if (fs::exists(kRos2))
    for (const auto& e : fs::recursive_directory_iterator(kRos2)) {
      const std::string n = e.path().filename().string();
      if (n.size() > 20 && n.substr(n.size() - 20) == ".sensor_decoded.json")
        oracles.push_back(e.path());
    }
  if (oracles.empty()) GTEST_SKIP() << kRos2 << " absent";
  int checked = 0;
  for (const fs::path& oracle : oracles) {
    SCOPED_TRACE(oracle.string());
    // .../<folder>/_oracle/<relative>.sensor_decoded.json -> .../<folder>/<relative>
    const std::string o = oracle.string();
    const auto cut = o.find("/_oracle/");
    const std::string bag = o.substr(0, cut) + "/" + o.substr(cut + 9, o.size() - cut - 9 - 20);
    const Json expected = test::parse_json(test::read_file(oracle));
    std::vector<std::vector<std::uint8_t>> payloads;
    std::vector<std::string> types;
    Ros2BagReader(bag).messages([&](const Ros2Message& m) {
      payloads.emplace_back(m.data, m.data + m.size);
      types.push_back(m.topic->type);
    });
    for (const Json& e : expected.array) {
      const auto index = static_cast<std::size_t>(number(e["index"]));
      ASSERT_LT(index, payloads.size());
      const auto& p = payloads[index];
      const std::string type = ros2_type_name(e["type"].text);
      EXPECT_EQ(ros2_type_name(types[index]), type);
      std::size_t consumed = 0;
      Ros2Header header;
      const std::uint8_t* data = nullptr;
      std::size_t data_size = 0;
      if (type == "sensor_msgs/msg/Image") {
        const Ros2Image m = decode_ros2_image(p.data(), p.size(), bag, &consumed);
        header = m.header;
        EXPECT_EQ(m.height, number(e["height"]));
        EXPECT_EQ(m.width, number(e["width"]));
        EXPECT_EQ(m.encoding, e["encoding"].text);
        EXPECT_EQ(m.is_bigendian, number(e["is_bigendian"]));
        EXPECT_EQ(m.step, number(e["step"]));
        data = m.data;
        data_size = m.data_size;
        // The synthetic bags' images carry fewer pixel bytes than their size
        // says: decoded, but not an image.
        if (m.data_size >= static_cast<std::size_t>(m.step) * m.height) {
          EXPECT_EQ(ros2_image_to_mono8(m, bag).cols, static_cast<int>(m.width));
        } else {
          EXPECT_THROW(ros2_image_to_mono8(m, bag), InputError);
        }
      } else if (type == "sensor_msgs/msg/CompressedImage") {
        const Ros2CompressedImage m =
            decode_ros2_compressed_image(p.data(), p.size(), bag, &consumed);
        header = m.header;
        EXPECT_EQ(m.format, e["format"].text);
        // A real JPEG or PNG decodes; the synthetic bags' few bytes behind a
        // JPEG marker do not.
        const std::string head = hex8(m.data, m.data_size);
        if ((head.rfind("ffd8", 0) == 0 || head.rfind("89504e47", 0) == 0) && m.data_size > 1024) {
          EXPECT_GT(ros2_compressed_image_to_mono8(m, bag).rows, 0);
        } else {
          EXPECT_THROW(ros2_compressed_image_to_mono8(m, bag), InputError);
        }
        data = m.data;
        data_size = m.data_size;
      } else if (type == "sensor_msgs/msg/Imu") {
        const Ros2Imu m = decode_ros2_imu(p.data(), p.size(), bag, &consumed);
        header = m.header;
        expect_doubles(e["orientation"], m.orientation.data(), 4, "orientation");
        expect_doubles(e["orientation_covariance"], m.orientation_covariance.data(), 9, "oc");
        expect_doubles(e["angular_velocity"], m.angular_velocity.data(), 3, "angular_velocity");
        expect_doubles(e["angular_velocity_covariance"], m.angular_velocity_covariance.data(), 9,
                       "avc");
        expect_doubles(e["linear_acceleration"], m.linear_acceleration.data(), 3, "la");
        expect_doubles(e["linear_acceleration_covariance"], m.linear_acceleration_covariance.data(),
                       9, "lac");
      } else {
        ADD_FAILURE() << "unexpected type " << type;
        continue;
      }
      EXPECT_EQ(header.sec, number(e["header"]["stamp"].array[0]));
      EXPECT_EQ(header.nanosec, number(e["header"]["stamp"].array[1]));
      EXPECT_EQ(header.frame_id, e["header"]["frame_id"].text);
      EXPECT_EQ(consumed, number(e["consumed"]));
      EXPECT_EQ(p.size(), number(e["size"]));
      if (data) {
        EXPECT_EQ(data_size, number(e["data"]["len"]));
        EXPECT_EQ(crc32(data, data_size), number(e["data"]["crc32"]));
        EXPECT_EQ(hex8(data, data_size), e["data"]["head_hex"].text);
      }
      ++checked;
    }
  }
  std::printf("decoded %d sensor messages as their oracles\n", checked);
  EXPECT_GE(checked, 15);
}

TEST(Ros2Messages, EncodedMessagesDecodeBack) {
  cv::Mat image(5, 7, CV_8UC1);
  for (int i = 0; i < image.rows * image.cols; ++i) image.data[i] = static_cast<std::uint8_t>(i);
  const Ros2Header header = Ros2Header::at(1'700'000'001'250'000'000LL, "cam0");
  const auto bytes = encode_ros2_image(header, image);
  std::size_t consumed = 0;
  const Ros2Image m = decode_ros2_image(bytes.data(), bytes.size(), "test", &consumed);
  EXPECT_EQ(consumed, bytes.size());
  EXPECT_EQ(m.header.stamp(), header.stamp());
  EXPECT_EQ(m.header.frame_id, "cam0");
  EXPECT_EQ(cv::norm(ros2_image_to_mono8(m, "test"), image, cv::NORM_INF), 0.0);

  ImuSample s;
  s.t = header.stamp();
  s.gyro = {0.1, -0.2, 0.3};
  s.accel = {9.7, 0.05, -0.4};
  const auto imu_bytes = encode_ros2_imu(header, s);
  // sec, nanosec, frame_id "cam0" (4 + 5 bytes): 17 bytes, padded to 24 for
  // the doubles.
  EXPECT_EQ(imu_bytes.size(), 4u + 24 + 8 * (4 + 9 + 3 + 9 + 3 + 9));
  const Ros2Imu imu = decode_ros2_imu(imu_bytes.data(), imu_bytes.size(), "test", &consumed);
  EXPECT_EQ(consumed, imu_bytes.size());
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(imu.angular_velocity[i], s.gyro[i]);
    EXPECT_EQ(imu.linear_acceleration[i], s.accel[i]);
  }
  // Every cut is a one-line error naming a field.
  for (std::size_t n = 0; n < imu_bytes.size(); ++n) {
    try {
      decode_ros2_imu(imu_bytes.data(), n, "bag.db3: topic '/imu'");
      ADD_FAILURE() << "a payload cut to " << n << " bytes decoded";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind("bag.db3: topic '/imu': CDR payload", 0), 0u) << what;
    }
  }
}

// A ground-truth pose with a zero quaternion (no orientation) is an error
// naming where it came from, not a NaN pose in groundtruth.tum.
TEST(Ros2Messages, AZeroQuaternionPoseIsAnError) {
  const Ros2Header header = Ros2Header::at(1'700'000'001'250'000'000LL, "world");
  Pose pose(Eigen::Vector3d(1, 2, 3), Eigen::Quaterniond::Identity());
  const auto fine = encode_ros2_pose_stamped(header, pose);
  EXPECT_EQ(decode_ros2_pose_stamped(fine.data(), fine.size(), "gt").pose.p, pose.p);
  pose.q.coeffs().setZero();  // written as recorded, not normalised
  const auto zero = encode_ros2_pose_stamped(header, pose);
  EXPECT_EQ(test::error_of([&] {
              decode_ros2_pose_stamped(zero.data(), zero.size(), "bag: topic '/groundtruth'");
            }),
            "bag: topic '/groundtruth': quaternion norm 0.000000 is far from 1");
}

// The same Imu in big-endian CDR (encapsulation 0x0000): fields in network
// order, the same alignment.
TEST(Ros2Messages, BigEndianCdrDecodes) {
  std::vector<std::uint8_t> be = {0x00, 0x00, 0x00, 0x00};
  const auto put = [&be](auto v) {
    while ((be.size() - 4) % sizeof(v) != 0) be.push_back(0);
    std::uint8_t b[sizeof(v)];
    std::memcpy(b, &v, sizeof(v));
    for (std::size_t i = sizeof(v); i-- > 0;) be.push_back(b[i]);
  };
  put(std::int32_t{12});
  put(std::uint32_t{345});
  put(std::uint32_t{4});
  for (const char c : std::string("imu")) be.push_back(static_cast<std::uint8_t>(c));
  be.push_back(0);
  for (int i = 0; i < 4 + 9; ++i) put(0.5 * i);
  for (int i = 0; i < 3 + 9; ++i) put(1.5 + i);
  for (int i = 0; i < 3 + 9; ++i) put(-2.0 - i);
  std::size_t consumed = 0;
  const Ros2Imu m = decode_ros2_imu(be.data(), be.size(), "be", &consumed);
  EXPECT_EQ(consumed, be.size());
  EXPECT_EQ(m.header.sec, 12);
  EXPECT_EQ(m.header.nanosec, 345u);
  EXPECT_EQ(m.header.frame_id, "imu");
  EXPECT_EQ(m.orientation[3], 1.5);
  EXPECT_EQ(m.angular_velocity[2], 3.5);
  EXPECT_EQ(m.linear_acceleration[0], -2.0);
  // XCDR2 (0x0007) is refused by name.
  std::vector<std::uint8_t> xcdr2 = be;
  xcdr2[1] = 0x07;
  try {
    decode_ros2_imu(xcdr2.data(), xcdr2.size(), "x");
    ADD_FAILURE() << "XCDR2 decoded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("encapsulation 0x0007"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fmc
