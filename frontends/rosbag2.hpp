// ROS 2 bags as rosbag2 stores them (../shared/reference/ros2/
// rosbag2_format_notes.md): a bag directory (metadata.yaml naming its .db3
// or .mcap files, split bags read in order), a bare sqlite3 .db3 or a bare
// .mcap. sqlite3 files of every schema version (1: topics without QoS and
// type names without /msg/, through 4), read through Debian's libsqlite3;
// MCAP through frontends/mcap.hpp. Messages come serialized (CDR for ROS 2;
// frontends/ros2_messages.hpp decodes the sensor types).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace fmc {

struct Ros2Topic {
  std::string name, type, serialization_format;
  // Filled by Ros2BagReader::topics(): the count and the first and last log
  // times (ns; 0 without messages).
  std::uint64_t message_count = 0;
  std::int64_t first_time = 0, last_time = 0;
};

struct Ros2Message {
  const Ros2Topic* topic = nullptr;
  std::int64_t log_time = 0;                 // ns, the recorder's receive time
  std::optional<std::int64_t> publish_time;  // MCAP only
  std::uint32_t sequence = 0;                // MCAP only
  const std::uint8_t* data = nullptr;        // the serialized message
  std::size_t size = 0;
  const std::string* file = nullptr;  // the .db3 or .mcap it is in
};

// Messages one at a time (what a sensor stream needs): a bag's files in
// order, each sqlite3 file by log time (ties by row), each MCAP file in the
// order its records are written (rosbag2 writes them by log time). The
// message's bytes stay valid until the next call.
class Ros2MessageCursor {
 public:
  virtual ~Ros2MessageCursor() = default;
  virtual std::optional<Ros2Message> next() = 0;
};

class Ros2BagReader {
 public:
  // A bag directory, .db3 or .mcap; a path that is none of them, a
  // metadata.yaml naming a missing file or an unknown storage is an
  // InputError naming the file and field.
  explicit Ros2BagReader(const std::string& path);

  const std::string& path() const { return path_; }
  const std::string& storage() const { return storage_; }  // "sqlite3" or "mcap"
  const std::vector<std::string>& files() const { return files_; }

  // Every message as Ros2MessageCursor gives them; only those of `topics`
  // when given (other messages' payloads are not read). Topic pointers stay
  // valid while the reader lives; the cursor must not outlive it.
  std::unique_ptr<Ros2MessageCursor> cursor(std::set<std::string> topics = {});
  void messages(const std::function<void(const Ros2Message&)>& visit,
                const std::set<std::string>& topics = {});
  // Every topic of the bag with its message count: from sqlite3's messages
  // table, from an MCAP summary's statistics, or (MCAP without them) by
  // walking the file.
  std::vector<Ros2Topic> topics();

 private:
  class FilesCursor;
  friend class FilesCursor;
  Ros2Topic* topic(const std::string& name, const std::string& type, const std::string& format);

  std::string path_, storage_;
  std::vector<std::string> files_;
  std::vector<std::unique_ptr<Ros2Topic>> topics_;  // stable addresses
};

// Whether `path` looks like a ROS 2 bag (a directory with metadata.yaml, a
// .db3 or a .mcap file).
bool is_ros2_bag(const std::string& path);

}  // namespace fmc
