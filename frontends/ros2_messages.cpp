#include "frontends/ros2_messages.hpp"

#include <algorithm>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <tuple>

#include "core/error.hpp"
#include "frontends/image_decoder.hpp"

namespace fmc {

namespace {

bool host_is_big_endian() {
  const std::uint16_t one = 1;
  std::uint8_t first = 0;
  std::memcpy(&first, &one, 1);
  return first == 0;
}

// XCDR1 reading from the alignment origin after the encapsulation header.
class CdrReader {
 public:
  CdrReader(const std::uint8_t* payload, std::size_t size, std::string where)
      : p_(payload), size_(size), where_(std::move(where)) {
    if (size < 4)
      throw InputError(where_ + ": CDR payload of " + std::to_string(size) +
                       " bytes, shorter than its 4-byte encapsulation header");
    // Encapsulation kind, big endian: 0x0000 CDR_BE, 0x0001 CDR_LE.
    if (p_[0] != 0x00 || (p_[1] != 0x00 && p_[1] != 0x01))
      throw InputError(where_ + ": CDR encapsulation 0x" + hex(p_[0]) + hex(p_[1]) +
                       " (only plain CDR, 0x0000 and 0x0001, is read)");
    little_ = p_[1] == 0x01;
    at_ = 4;
  }

  template <typename T>
  T number(const char* field) {
    align(sizeof(T), field);
    need(sizeof(T), field);
    std::uint8_t bytes[sizeof(T)];
    for (std::size_t i = 0; i < sizeof(T); ++i)
      bytes[i] = little_ ? p_[at_ + i] : p_[at_ + sizeof(T) - 1 - i];
    T v;
    std::memcpy(&v, bytes, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::string string(const char* field) {
    const std::uint32_t n = number<std::uint32_t>(field);  // includes the NUL
    need(n, field);
    if (n == 0) return {};
    std::string s(reinterpret_cast<const char*>(p_ + at_), n - 1);
    at_ += n;
    return s;
  }
  // A uint8[] sequence: count, then the bytes (viewed, not copied).
  std::pair<const std::uint8_t*, std::size_t> bytes(const char* field) {
    const std::uint32_t n = number<std::uint32_t>(field);
    need(n, field);
    const std::uint8_t* start = p_ + at_;
    at_ += n;
    return {start, n};
  }
  Ros2Header header() {
    Ros2Header h;
    h.sec = number<std::int32_t>("header.stamp.sec");
    h.nanosec = number<std::uint32_t>("header.stamp.nanosec");
    h.frame_id = string("header.frame_id");
    return h;
  }
  template <std::size_t N>
  std::array<double, N> doubles(const char* field) {
    std::array<double, N> v{};
    for (double& x : v) x = number<double>(field);
    return v;
  }
  std::size_t consumed() const { return at_; }

 private:
  static std::string hex(std::uint8_t b) {
    const char* digits = "0123456789abcdef";
    return {digits[b >> 4], digits[b & 15]};
  }
  void align(std::size_t n, const char* field) {
    const std::size_t from_origin = at_ - 4;
    const std::size_t pad = (n - from_origin % n) % n;
    need(pad, field);
    at_ += pad;
  }
  void need(std::size_t n, const char* field) const {
    if (n > size_ - at_)
      throw InputError(where_ + ": CDR payload of " + std::to_string(size_) +
                       " bytes is shorter than its fields ('" + field + "' needs " +
                       std::to_string(n) + " bytes at byte " + std::to_string(at_) + ")");
  }
  const std::uint8_t* p_;
  std::size_t size_, at_ = 0;
  std::string where_;
  bool little_ = true;
};

// Little-endian CDR writing, aligned from the origin after the header.
class CdrWriter {
 public:
  CdrWriter() : out_{0x00, 0x01, 0x00, 0x00} {}
  template <typename T>
  void number(T v) {
    while ((out_.size() - 4) % sizeof(T) != 0) out_.push_back(0);
    std::uint8_t bytes[sizeof(T)];
    std::memcpy(bytes, &v, sizeof(T));
    if (host_is_big_endian()) std::reverse(bytes, bytes + sizeof(T));
    out_.insert(out_.end(), bytes, bytes + sizeof(T));
  }
  void string(const std::string& s) {
    number(static_cast<std::uint32_t>(s.size() + 1));
    out_.insert(out_.end(), s.begin(), s.end());
    out_.push_back(0);
  }
  void header(const Ros2Header& h) {
    number(h.sec);
    number(h.nanosec);
    string(h.frame_id);
  }
  void bytes(const std::uint8_t* data, std::size_t n) {
    number(static_cast<std::uint32_t>(n));
    out_.insert(out_.end(), data, data + n);
  }
  std::vector<std::uint8_t> take() { return std::move(out_); }

 private:
  std::vector<std::uint8_t> out_;
};

static_assert(sizeof(double) == 8 && sizeof(float) == 4, "IEEE 754 sizes");

}  // namespace

Ros2Header Ros2Header::at(TimeNs t, std::string frame_id) {
  Ros2Header h;
  h.sec = static_cast<std::int32_t>(t / kNanosecondsPerSecond);
  h.nanosec = static_cast<std::uint32_t>(t % kNanosecondsPerSecond);
  h.frame_id = std::move(frame_id);
  return h;
}

Ros2Image decode_ros2_image(const std::uint8_t* payload, std::size_t size, const std::string& where,
                            std::size_t* consumed) {
  CdrReader r(payload, size, where);
  Ros2Image m;
  m.header = r.header();
  m.height = r.number<std::uint32_t>("height");
  m.width = r.number<std::uint32_t>("width");
  m.encoding = r.string("encoding");
  m.is_bigendian = r.number<std::uint8_t>("is_bigendian");
  m.step = r.number<std::uint32_t>("step");
  std::tie(m.data, m.data_size) = r.bytes("data");
  if (consumed) *consumed = r.consumed();
  return m;
}

Ros2CompressedImage decode_ros2_compressed_image(const std::uint8_t* payload, std::size_t size,
                                                 const std::string& where, std::size_t* consumed) {
  CdrReader r(payload, size, where);
  Ros2CompressedImage m;
  m.header = r.header();
  m.format = r.string("format");
  std::tie(m.data, m.data_size) = r.bytes("data");
  if (consumed) *consumed = r.consumed();
  return m;
}

Ros2Imu decode_ros2_imu(const std::uint8_t* payload, std::size_t size, const std::string& where,
                        std::size_t* consumed) {
  CdrReader r(payload, size, where);
  Ros2Imu m;
  m.header = r.header();
  m.orientation = r.doubles<4>("orientation");
  m.orientation_covariance = r.doubles<9>("orientation_covariance");
  m.angular_velocity = r.doubles<3>("angular_velocity");
  m.angular_velocity_covariance = r.doubles<9>("angular_velocity_covariance");
  m.linear_acceleration = r.doubles<3>("linear_acceleration");
  m.linear_acceleration_covariance = r.doubles<9>("linear_acceleration_covariance");
  if (consumed) *consumed = r.consumed();
  return m;
}

Ros2PoseStamped decode_ros2_pose_stamped(const std::uint8_t* payload, std::size_t size,
                                         const std::string& where, std::size_t* consumed) {
  CdrReader r(payload, size, where);
  Ros2PoseStamped m;
  m.header = r.header();
  const auto p = r.doubles<3>("pose.position");
  const auto q = r.doubles<4>("pose.orientation");
  const Eigen::Vector3d position(p[0], p[1], p[2]);
  const Eigen::Quaterniond orientation(q[3], q[0], q[1], q[2]);
  if (const std::string problem = recorded_pose_problem(position, orientation); !problem.empty())
    throw InputError(where + ": " + problem);
  m.pose = Pose(position, orientation);
  if (consumed) *consumed = r.consumed();
  return m;
}

std::vector<std::uint8_t> encode_ros2_pose_stamped(const Ros2Header& header, const Pose& pose) {
  CdrWriter w;
  w.header(header);
  for (int i = 0; i < 3; ++i) w.number(pose.p[i]);
  for (const double c : {pose.q.x(), pose.q.y(), pose.q.z(), pose.q.w()}) w.number(c);
  return w.take();
}

std::vector<std::uint8_t> encode_ros2_image(const Ros2Header& header, const cv::Mat& mono8) {
  CV_Assert(mono8.type() == CV_8UC1);
  CdrWriter w;
  w.header(header);
  w.number(static_cast<std::uint32_t>(mono8.rows));
  w.number(static_cast<std::uint32_t>(mono8.cols));
  w.string("mono8");
  w.number(std::uint8_t{0});
  w.number(static_cast<std::uint32_t>(mono8.cols));
  const cv::Mat packed = mono8.isContinuous() ? mono8 : mono8.clone();
  w.bytes(packed.data, packed.total());
  return w.take();
}

std::vector<std::uint8_t> encode_ros2_imu(const Ros2Header& header, const ImuSample& sample) {
  CdrWriter w;
  w.header(header);
  // Orientation unknown: covariance -1 in its first element (sensor_msgs/Imu).
  for (const double q : {0.0, 0.0, 0.0, 1.0}) w.number(q);
  for (int i = 0; i < 9; ++i) w.number(i == 0 ? -1.0 : 0.0);
  for (int i = 0; i < 3; ++i) w.number(sample.gyro[i]);
  for (int i = 0; i < 9; ++i) w.number(0.0);
  for (int i = 0; i < 3; ++i) w.number(sample.accel[i]);
  for (int i = 0; i < 9; ++i) w.number(0.0);
  return w.take();
}

std::string ros2_type_name(const std::string& type) {
  const auto slash = type.find('/');
  if (slash == std::string::npos || type.find('/', slash + 1) != std::string::npos) return type;
  return type.substr(0, slash) + "/msg/" + type.substr(slash + 1);
}

cv::Mat raw_image_to_mono8(const std::string& encoding, std::uint32_t height, std::uint32_t width,
                           std::uint32_t step, bool big_endian, const std::uint8_t* data,
                           std::size_t size, const std::string& where) {
  struct Layout {
    const char* name;
    int type, bytes_per_pixel, to_gray;  // to_gray: cvtColor code, -1 none
  };
  static const Layout kLayouts[] = {{"mono8", CV_8UC1, 1, -1},
                                    {"8UC1", CV_8UC1, 1, -1},
                                    {"mono16", CV_16UC1, 2, -1},
                                    {"16UC1", CV_16UC1, 2, -1},
                                    {"rgb8", CV_8UC3, 3, cv::COLOR_RGB2GRAY},
                                    {"bgr8", CV_8UC3, 3, cv::COLOR_BGR2GRAY},
                                    {"rgba8", CV_8UC4, 4, cv::COLOR_RGBA2GRAY},
                                    {"bgra8", CV_8UC4, 4, cv::COLOR_BGRA2GRAY}};
  const Layout* layout = nullptr;
  for (const Layout& l : kLayouts)
    if (encoding == l.name) layout = &l;
  if (!layout)
    throw InputError(where + ": image encoding '" + encoding +
                     "' (expected mono8, mono16, rgb8, bgr8, rgba8 or bgra8)");
  if (height == 0 || width == 0 ||
      step < static_cast<std::uint64_t>(width) * layout->bytes_per_pixel ||
      size < static_cast<std::uint64_t>(step) * height)
    throw InputError(where + ": " + std::to_string(width) + "x" + std::to_string(height) + " " +
                     encoding + " image with step " + std::to_string(step) + " and " +
                     std::to_string(size) + " bytes of pixels (truncated or inconsistent)");
  const cv::Mat view(static_cast<int>(height), static_cast<int>(width), layout->type,
                     const_cast<std::uint8_t*>(data), step);
  cv::Mat gray;
  if (layout->type == CV_16UC1) {
    cv::Mat wide = view.clone();
    if (big_endian != (host_is_big_endian())) {
      // Swap to the host's order before scaling.
      for (int y = 0; y < wide.rows; ++y) {
        auto* row = wide.ptr<std::uint16_t>(y);
        for (int x = 0; x < wide.cols; ++x)
          row[x] = static_cast<std::uint16_t>((row[x] << 8) | (row[x] >> 8));
      }
    }
    wide.convertTo(gray, CV_8UC1, 1.0 / 256.0);
  } else if (layout->to_gray < 0) {
    gray = view.clone();
  } else {
    cv::cvtColor(view, gray, layout->to_gray);
  }
  return gray;
}

cv::Mat ros2_image_to_mono8(const Ros2Image& image, const std::string& where) {
  return raw_image_to_mono8(image.encoding, image.height, image.width, image.step,
                            image.is_bigendian != 0, image.data, image.data_size, where);
}

cv::Mat compressed_image_to_mono8(const std::uint8_t* data, std::size_t size,
                                  const std::string& format, const std::string& where) {
  return decode_gray_image(data, size, where + " (compressed image, format '" + format + "')");
}

cv::Mat ros2_compressed_image_to_mono8(const Ros2CompressedImage& image, const std::string& where) {
  return compressed_image_to_mono8(image.data, image.data_size, image.format, where);
}

}  // namespace fmc
