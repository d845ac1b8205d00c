#include "frontends/rosbag2_writer.hpp"

#include <sqlite3.h>

#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "frontends/mcap_writer.hpp"
#include "frontends/ros2_messages.hpp"

namespace fmc {

namespace fs = std::filesystem;

namespace {

// ros2msg definitions (ros2/common_interfaces, rcl_interfaces; comments
// dropped): the type's own text, then each type it uses after a line of 80
// '=' and "MSG: pkg/Type".
const std::map<std::string, std::string> kDefinitions = {
    {"builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"},
    {"std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"},
    {"geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"},
    {"geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"},
    {"geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"},
    {"geometry_msgs/Pose", "Point position\nQuaternion orientation\n"},
    {"sensor_msgs/msg/Image",
     "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 "
     "is_bigendian\nuint32 step\nuint8[] data\n"},
    {"sensor_msgs/msg/Imu",
     "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] "
     "orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\nfloat64[9] "
     "angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\nfloat64[9] "
     "linear_acceleration_covariance\n"},
    {"geometry_msgs/msg/PoseStamped", "std_msgs/Header header\nPose pose\n"},
};
const std::map<std::string, std::vector<std::string>> kDependencies = {
    {"sensor_msgs/msg/Image", {"std_msgs/Header", "builtin_interfaces/Time"}},
    {"sensor_msgs/msg/Imu",
     {"std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Quaternion",
      "geometry_msgs/Vector3"}},
    {"geometry_msgs/msg/PoseStamped",
     {"std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Pose", "geometry_msgs/Point",
      "geometry_msgs/Quaternion"}},
};

std::string definition(const std::string& type) {
  const auto own = kDefinitions.find(type);
  if (own == kDefinitions.end()) return "";
  std::string text = own->second;
  const auto deps = kDependencies.find(type);
  if (deps != kDependencies.end())
    for (const std::string& d : deps->second)
      text += std::string(80, '=') + "\nMSG: " + d + "\n" + kDefinitions.at(d);
  return text;
}

struct SqliteClose {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct SqliteFinalize {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};

}  // namespace

struct Ros2BagWriter::Storage {
  std::unique_ptr<mcap::McapWriter> mcap;
  std::map<std::string, std::uint16_t> channels;
  std::unique_ptr<sqlite3, SqliteClose> db;
  std::unique_ptr<sqlite3_stmt, SqliteFinalize> insert;
  std::string file;

  void exec(const std::string& sql) const {
    char* message = nullptr;
    if (sqlite3_exec(db.get(), sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
      const std::string why = message ? message : "unknown error";
      sqlite3_free(message);
      throw Error(file + ": sqlite3: " + why);
    }
  }
  void bind_text(sqlite3_stmt* s, int i, const std::string& v) const {
    sqlite3_bind_text(s, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  }
  void step(sqlite3_stmt* s) const {
    if (sqlite3_step(s) != SQLITE_DONE)
      throw Error(file + ": sqlite3: " + sqlite3_errmsg(db.get()) + " (disk full?)");
    sqlite3_reset(s);
  }
};

Ros2BagWriter::Ros2BagWriter(const std::string& directory, const std::string& storage)
    : directory_(directory), storage_(storage), out_(std::make_unique<Storage>()) {
  if (storage_ != "mcap" && storage_ != "sqlite3")
    throw Error("ROS 2 bag storage '" + storage_ + "': expected mcap or sqlite3");
  std::error_code ec;
  if (fs::exists(fs::path(directory_) / "metadata.yaml", ec))
    throw Error(directory_ + ": holds a bag already (metadata.yaml); not overwritten");
  fs::create_directories(directory_, ec);
  if (ec) throw Error(directory_ + ": cannot create (" + ec.message() + ")");
  const std::string stem = fs::path(directory_).filename().string().empty()
                               ? "bag"
                               : fs::path(directory_).filename().string();
  data_file_ = stem + (storage_ == "mcap" ? "_0.mcap" : "_0.db3");
  out_->file = (fs::path(directory_) / data_file_).string();
  if (fs::exists(out_->file, ec)) throw Error(out_->file + ": exists; not overwritten");
  if (storage_ == "mcap") {
    out_->mcap = std::make_unique<mcap::McapWriter>(out_->file);
    return;
  }
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(out_->file.c_str(), &raw,
                                 SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  out_->db.reset(raw);
  if (rc != SQLITE_OK)
    throw Error(out_->file + ": cannot create (" + (raw ? sqlite3_errmsg(raw) : "no memory") + ")");
  // rosbag2's schema version 4 (rosbag2_format_notes.md, section 1).
  out_->exec(
      "PRAGMA journal_mode=MEMORY; PRAGMA synchronous=OFF;"
      "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);"
      "INSERT INTO schema VALUES (4, 'fmc-svil');"
      "CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, "
      "metadata TEXT NOT NULL);"
      "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, "
      "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, "
      "type_description_hash TEXT NOT NULL);"
      "CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, "
      "encoding TEXT NOT NULL, encoded_message_definition TEXT NOT NULL, "
      "type_description_hash TEXT NOT NULL);"
      "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp "
      "INTEGER NOT NULL, data BLOB NOT NULL);"
      "BEGIN;");
  sqlite3_stmt* insert = nullptr;
  if (sqlite3_prepare_v2(out_->db.get(),
                         "INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)", -1,
                         &insert, nullptr) != SQLITE_OK)
    throw Error(out_->file + ": sqlite3: " + sqlite3_errmsg(out_->db.get()));
  out_->insert.reset(insert);
}

Ros2BagWriter::~Ros2BagWriter() {
  if (closed_) return;
  try {
    close();
  } catch (const Error&) {
    // Unreported by design: close() is how a caller learns of it.
  }
}

void Ros2BagWriter::write(const std::string& topic, const std::string& type, TimeNs t,
                          const std::vector<std::uint8_t>& cdr) {
  if (closed_) throw Error(out_->file + ": write after close");
  auto it = topics_.find(topic);
  if (it == topics_.end()) {
    TopicInfo info{type, static_cast<int>(topics_.size() + 1), 0};
    if (out_->mcap) {
      const auto schema = out_->mcap->add_schema(type, "ros2msg", [&] {
        const std::string d = definition(type);
        return mcap::Bytes(d.begin(), d.end());
      }());
      out_->channels[topic] = out_->mcap->add_channel(
          schema, topic, "cdr", {{"offered_qos_profiles", ""}, {"topic_type_hash", ""}});
    } else {
      sqlite3_stmt* raw = nullptr;
      sqlite3_prepare_v2(out_->db.get(), "INSERT INTO topics VALUES (?, ?, ?, 'cdr', '', '')", -1,
                         &raw, nullptr);
      const std::unique_ptr<sqlite3_stmt, SqliteFinalize> s(raw);
      sqlite3_bind_int(s.get(), 1, info.id);
      out_->bind_text(s.get(), 2, topic);
      out_->bind_text(s.get(), 3, type);
      out_->step(s.get());
      sqlite3_stmt* def = nullptr;
      sqlite3_prepare_v2(out_->db.get(),
                         "INSERT INTO message_definitions(topic_type, encoding, "
                         "encoded_message_definition, type_description_hash) VALUES (?, "
                         "'ros2msg', ?, '')",
                         -1, &def, nullptr);
      const std::unique_ptr<sqlite3_stmt, SqliteFinalize> d(def);
      out_->bind_text(d.get(), 1, type);
      out_->bind_text(d.get(), 2, definition(type));
      out_->step(d.get());
    }
    it = topics_.emplace(topic, info).first;
  } else if (it->second.type != type) {
    throw Error(out_->file + ": topic '" + topic + "' is " + it->second.type + ", not " + type);
  }
  if (out_->mcap) {
    out_->mcap->write(out_->channels.at(topic), static_cast<std::uint64_t>(t),
                      static_cast<std::uint64_t>(t), cdr.data(), cdr.size());
  } else {
    sqlite3_stmt* s = out_->insert.get();
    sqlite3_bind_int(s, 1, it->second.id);
    sqlite3_bind_int64(s, 2, t);
    sqlite3_bind_blob(s, 3, cdr.data(), static_cast<int>(cdr.size()), SQLITE_STATIC);
    out_->step(s);
  }
  ++it->second.count;
  first_ = messages_ == 0 ? t : std::min(first_, t);
  last_ = messages_ == 0 ? t : std::max(last_, t);
  ++messages_;
}

void Ros2BagWriter::write_image(const std::string& topic, TimeNs t, const cv::Mat& mono8,
                                const std::string& frame_id) {
  write(topic, "sensor_msgs/msg/Image", t, encode_ros2_image(Ros2Header::at(t, frame_id), mono8));
}

void Ros2BagWriter::write_imu(const std::string& topic, const ImuSample& sample,
                              const std::string& frame_id) {
  write(topic, "sensor_msgs/msg/Imu", sample.t,
        encode_ros2_imu(Ros2Header::at(sample.t, frame_id), sample));
}

void Ros2BagWriter::write_pose(const std::string& topic, TimeNs t, const Pose& pose,
                               const std::string& frame_id) {
  write(topic, "geometry_msgs/msg/PoseStamped", t,
        encode_ros2_pose_stamped(Ros2Header::at(t, frame_id), pose));
}

void Ros2BagWriter::write_metadata() {
  const std::string path = (fs::path(directory_) / "metadata.yaml").string();
  std::ofstream out(path);
  const long long duration = messages_ ? static_cast<long long>(last_ - first_) : 0;
  out << "rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: " << storage_
      << "\n  duration:\n    nanoseconds: " << duration
      << "\n  starting_time:\n    nanoseconds_since_epoch: " << first_
      << "\n  message_count: " << messages_ << "\n  topics_with_message_count:\n";
  for (const auto& [name, info] : topics_)
    out << "    - topic_metadata:\n        name: " << name << "\n        type: " << info.type
        << "\n        serialization_format: cdr\n        offered_qos_profiles: \"\"\n"
        << "        type_description_hash: \"\"\n      message_count: " << info.count << "\n";
  out << "  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - "
      << data_file_ << "\n  files:\n    - path: " << data_file_
      << "\n      starting_time:\n        nanoseconds_since_epoch: " << first_
      << "\n      duration:\n        nanoseconds: " << duration
      << "\n      message_count: " << messages_ << "\n  custom_data: ~\n  ros_distro: fmc-svil\n";
  out.close();
  if (!out) throw Error(path + ": write failed");
}

void Ros2BagWriter::close() {
  if (closed_) return;
  closed_ = true;
  if (out_->mcap) {
    out_->mcap->close();
  } else {
    out_->insert.reset();
    out_->exec("COMMIT; CREATE INDEX timestamp_idx ON messages (timestamp ASC);");
    if (sqlite3_close(out_->db.release()) != SQLITE_OK)
      throw Error(out_->file + ": could not be closed");
  }
  write_metadata();
}

}  // namespace fmc
