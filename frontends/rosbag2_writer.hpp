// Writes a rosbag2 bag directory (what `ros2 bag record` leaves): DIR/
// metadata.yaml (version 8) and DIR/<name>_0.mcap (zstd chunks, summary;
// frontends/mcap_writer.hpp) or DIR/<name>_0.db3 (sqlite3 schema 4:
// schema, metadata, topics, message_definitions, messages with its
// timestamp index). Messages are serialized CDR; the writer_* helpers
// encode a flight's sensor_msgs/msg/Image (mono8), Imu and
// geometry_msgs/msg/PoseStamped, with their ros2msg definitions.
#pragma once

#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/imu_sample.hpp"
#include "core/pose.hpp"
#include "frontends/bag_stream.hpp"

namespace fmc {

class Ros2BagWriter final : public SensorBagWriter {
 public:
  // `storage`: "mcap" or "sqlite3". Creates `directory`, which must not hold
  // a bag already (metadata.yaml): a bag is never overwritten.
  Ros2BagWriter(const std::string& directory, const std::string& storage);
  ~Ros2BagWriter() override;
  Ros2BagWriter(const Ros2BagWriter&) = delete;
  Ros2BagWriter& operator=(const Ros2BagWriter&) = delete;

  void write_image(const std::string& topic, TimeNs t, const cv::Mat& mono8,
                   const std::string& frame_id) override;
  void write_imu(const std::string& topic, const ImuSample& sample,
                 const std::string& frame_id) override;
  void write_pose(const std::string& topic, TimeNs t, const Pose& pose,
                  const std::string& frame_id) override;
  // A serialized message of `type` on `topic` (registered on first use).
  void write(const std::string& topic, const std::string& type, TimeNs t,
             const std::vector<std::uint8_t>& cdr);
  // Finishes the data file and writes metadata.yaml; throws fmc::Error when
  // either could not be written.
  void close() override;

  const std::string& data_file() const { return data_file_; }

 private:
  struct Storage;
  struct TopicInfo {
    std::string type;
    int id = 0;
    std::uint64_t count = 0;
  };
  void write_metadata();

  std::string directory_, storage_, data_file_;
  std::unique_ptr<Storage> out_;
  std::map<std::string, TopicInfo> topics_;
  std::uint64_t messages_ = 0;
  TimeNs first_ = 0, last_ = 0;
  bool closed_ = false;
};

}  // namespace fmc
