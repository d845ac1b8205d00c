#include "frontends/ros_bag_format.hpp"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <tuple>
#include <vector>

#include "core/error.hpp"

namespace fmc {
namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr std::size_t kMagicSize = sizeof(kMagic) - 1;
// A chunk rosbag would decompress into one buffer: rosbag writes 768 KiB
// chunks by default; beyond this the size field is taken as corrupt.
constexpr std::uint64_t kMaxChunkBytes = std::uint64_t{1} << 30;
constexpr char kReindexHint[] = "; `rosbag reindex` rebuilds the index from the chunks written";

enum Op : std::uint8_t {
  kMessageData = 0x02,
  kBagHeader = 0x03,
  kIndexData = 0x04,
  kChunk = 0x05,
  kChunkInfo = 0x06,
  kConnection = 0x07
};

std::uint64_t little_endian(const std::string& bytes) {
  std::uint64_t v = 0;
  for (std::size_t i = bytes.size(); i-- > 0;) v = (v << 8) | static_cast<unsigned char>(bytes[i]);
  return v;
}

// The bag's bytes: reads that would go past the end are errors naming the
// offset and what was being read.
class BagBytes {
 public:
  explicit BagBytes(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw InputError(path + ": cannot open the ROS1 bag");
    in_.seekg(0, std::ios::end);
    size_ = static_cast<std::uint64_t>(in_.tellg());
  }
  std::uint64_t size() const { return size_; }
  const std::string& path() const { return path_; }

  std::string read(std::uint64_t at, std::uint64_t count, std::uint64_t end,
                   const std::string& what) {
    if (at > end || count > end - at) fail(at, what + " runs past the end of its " + scope(end));
    std::string out(count, '\0');
    in_.seekg(static_cast<std::streamoff>(at));
    in_.read(out.data(), static_cast<std::streamsize>(count));
    if (static_cast<std::uint64_t>(in_.gcount()) != count) fail(at, "cannot read " + what);
    return out;
  }

  [[noreturn]] void fail(std::uint64_t at, const std::string& problem) const {
    throw InputError(path_ + ": corrupt ROS1 bag at byte " + std::to_string(at) + ": " + problem);
  }

 private:
  std::string scope(std::uint64_t end) const { return end == size_ ? "file" : "chunk"; }

  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
};

struct Record {
  std::uint64_t at = 0;
  std::uint8_t op = 0;
  std::map<std::string, std::string> fields;
  std::uint64_t data_at = 0, data_size = 0;
  std::uint64_t end() const { return data_at + data_size; }
};

// name=value fields, each after its u32 length (a record header, or a
// connection record's data).
std::map<std::string, std::string> parse_fields(BagBytes& bag, const std::string& bytes,
                                                std::uint64_t at) {
  std::map<std::string, std::string> fields;
  std::size_t i = 0;
  while (i < bytes.size()) {
    if (bytes.size() - i < 4) bag.fail(at + i, "a header field's length is cut off");
    const std::uint64_t length = little_endian(bytes.substr(i, 4));
    if (length > bytes.size() - i - 4) bag.fail(at + i, "a header field runs past its header");
    const std::string field = bytes.substr(i + 4, length);
    const std::size_t equals = field.find('=');
    if (equals == std::string::npos) bag.fail(at + i, "a header field without '='");
    fields[field.substr(0, equals)] = field.substr(equals + 1);
    i += 4 + length;
  }
  return fields;
}

// The record at `at`, which must end by `end` (the file's or its chunk's).
Record read_record(BagBytes& bag, std::uint64_t at, std::uint64_t end) {
  Record r;
  r.at = at;
  const std::uint64_t header_size = little_endian(bag.read(at, 4, end, "a record's header length"));
  if (header_size > end - at - 4)
    bag.fail(at, "a record's header (" + std::to_string(header_size) +
                     " bytes) runs past the end of its " + (end == bag.size() ? "file" : "chunk"));
  const std::string header = bag.read(at + 4, header_size, end, "a record's header");
  r.fields = parse_fields(bag, header, at + 4);
  const auto op = r.fields.find("op");
  if (op == r.fields.end() || op->second.size() != 1) bag.fail(at, "a record without its op field");
  r.op = static_cast<std::uint8_t>(op->second[0]);
  const std::uint64_t data_length_at = at + 4 + header_size;
  r.data_size = little_endian(bag.read(data_length_at, 4, end, "a record's data length"));
  r.data_at = data_length_at + 4;
  if (r.data_size > end - std::min(end, r.data_at))
    bag.fail(at, "a record's data (" + std::to_string(r.data_size) + " bytes) runs past the end");
  return r;
}

std::uint64_t field(BagBytes& bag, const Record& r, const std::string& name, std::size_t size) {
  const auto it = r.fields.find(name);
  if (it == r.fields.end() || it->second.size() != size)
    bag.fail(r.at, "record op " + std::to_string(r.op) + " without a " + std::to_string(size) +
                       "-byte '" + name + "' field");
  return little_endian(it->second);
}

struct ChunkLayout {
  std::uint64_t size = 0;                                 // uncompressed
  std::optional<std::set<std::uint64_t>> record_offsets;  // uncompressed chunks only
};

}  // namespace

// The walk itself (check_ros_bag_structure remembers the files it passed):
// one case per record op of the ROS bag 2.0 format, each checked as the
// format's page describes it, one switch to read beside it (over the layout's
// 120 lines for that reason).
static void walk_ros_bag(const std::string& path) {
  BagBytes bag(path);
  const std::uint64_t size = bag.size();
  if (size < kMagicSize || bag.read(0, kMagicSize, size, "the format line") != kMagic)
    throw InputError(path + ": not a ROS1 bag of format 2.0 (no '#ROSBAG V2.0' line)");
  if (size < kMagicSize + 8)
    throw InputError(path + ": truncated ROS1 bag (" + std::to_string(size) +
                     " bytes: its bag header is cut off)");
  Record header;
  try {
    header = read_record(bag, kMagicSize, size);
  } catch (const InputError&) {
    throw InputError(path + ": truncated ROS1 bag (" + std::to_string(size) +
                     " bytes: its bag header is cut off)");
  }
  if (header.op != kBagHeader) bag.fail(kMagicSize, "the first record is not the bag header");
  const std::uint64_t index_pos = field(bag, header, "index_pos", 8);
  const std::uint64_t connection_count = field(bag, header, "conn_count", 4);
  const std::uint64_t chunk_count = field(bag, header, "chunk_count", 4);
  if (index_pos == 0)
    throw InputError(path + ": ROS1 bag without an index (the recording did not finish)" +
                     kReindexHint);
  if (index_pos >= size)
    throw InputError(path + ": truncated ROS1 bag (its index starts at byte " +
                     std::to_string(index_pos) + ", the file ends at byte " + std::to_string(size) +
                     ")" + kReindexHint);

  std::map<std::uint64_t, ChunkLayout> chunks;  // by file position
  std::set<std::uint64_t> connections;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> used_connections;  // (at, id)
  std::uint64_t index_connections = 0, chunk_infos = 0;
  std::optional<std::uint64_t> last_chunk;
  bool index_reached = false;
  for (std::uint64_t at = header.end(); at < size;) {
    if (at == index_pos) index_reached = true;
    if (at > index_pos && !index_reached)
      bag.fail(index_pos, "the bag header's index_pos is not the start of a record");
    const Record r = read_record(bag, at, size);
    switch (r.op) {
      case kChunk: {
        if (index_reached) bag.fail(at, "a chunk inside the index");
        const std::string compression =
            r.fields.count("compression") ? r.fields.at("compression") : "";
        ChunkLayout layout;
        layout.size = field(bag, r, "size", 4);
        if (compression == "none") {
          if (layout.size != r.data_size)
            bag.fail(at, "an uncompressed chunk whose size field (" + std::to_string(layout.size) +
                             ") is not its data's (" + std::to_string(r.data_size) + ")");
          layout.record_offsets.emplace();
          for (std::uint64_t inner = r.data_at; inner < r.end();) {
            const Record m = read_record(bag, inner, r.end());
            if (m.op == kMessageData) {
              used_connections.emplace_back(inner, field(bag, m, "conn", 4));
              (void)field(bag, m, "time", 8);
            } else if (m.op == kConnection) {
              connections.insert(field(bag, m, "conn", 4));
            } else {
              bag.fail(inner, "record op " + std::to_string(m.op) + " inside a chunk");
            }
            layout.record_offsets->insert(inner - r.data_at);
            inner = m.end();
          }
        } else if (compression == "bz2" || compression == "lz4") {
          if (layout.size > kMaxChunkBytes)
            bag.fail(at, "a chunk of " + std::to_string(layout.size) + " bytes uncompressed");
        } else {
          bag.fail(at, "a chunk compressed as '" + compression + "' (none, bz2 or lz4)");
        }
        chunks[at] = std::move(layout);
        last_chunk = at;
        break;
      }
      case kIndexData: {
        if (field(bag, r, "ver", 4) != 1) bag.fail(at, "index data of a version other than 1");
        used_connections.emplace_back(at, field(bag, r, "conn", 4));
        const std::uint64_t count = field(bag, r, "count", 4);
        if (!last_chunk || index_reached) bag.fail(at, "index data that follows no chunk");
        if (r.data_size != count * 12)
          bag.fail(at, "index data of " + std::to_string(count) + " entries in " +
                           std::to_string(r.data_size) + " bytes");
        const ChunkLayout& chunk = chunks.at(*last_chunk);
        const std::string entries = bag.read(r.data_at, r.data_size, size, "index data");
        for (std::uint64_t i = 0; i < count; ++i) {
          const std::uint64_t offset = little_endian(entries.substr(i * 12 + 8, 4));
          if (offset >= chunk.size ||
              (chunk.record_offsets && chunk.record_offsets->count(offset) == 0))
            bag.fail(r.data_at + i * 12, "an index entry at offset " + std::to_string(offset) +
                                             ", no message of its chunk");
        }
        break;
      }
      case kConnection:
        connections.insert(field(bag, r, "conn", 4));
        (void)parse_fields(bag, bag.read(r.data_at, r.data_size, size, "a connection"), r.data_at);
        if (index_reached) ++index_connections;
        break;
      case kChunkInfo: {
        if (!index_reached) bag.fail(at, "chunk info before the index");
        if (field(bag, r, "ver", 4) != 1) bag.fail(at, "chunk info of a version other than 1");
        if (chunks.count(field(bag, r, "chunk_pos", 8)) == 0)
          bag.fail(at, "chunk info whose chunk_pos is no chunk");
        (void)field(bag, r, "start_time", 8);
        (void)field(bag, r, "end_time", 8);
        const std::uint64_t count = field(bag, r, "count", 4);
        if (r.data_size != count * 8)
          bag.fail(at, "chunk info of " + std::to_string(count) + " connections in " +
                           std::to_string(r.data_size) + " bytes");
        const std::string entries = bag.read(r.data_at, r.data_size, size, "chunk info");
        for (std::uint64_t i = 0; i < count; ++i)
          used_connections.emplace_back(r.data_at + i * 8, little_endian(entries.substr(i * 8, 4)));
        ++chunk_infos;
        break;
      }
      case kMessageData:
        if (index_reached) bag.fail(at, "message data inside the index");
        used_connections.emplace_back(at, field(bag, r, "conn", 4));
        break;
      default:
        bag.fail(at, "a record of unknown op " + std::to_string(r.op));
    }
    at = r.end();
  }
  if (!index_reached)
    bag.fail(index_pos, "the bag header's index_pos is not the start of a record");
  if (index_connections != connection_count || chunk_infos != chunk_count)
    bag.fail(index_pos,
             "the index holds " + std::to_string(index_connections) + " connections and " +
                 std::to_string(chunk_infos) + " chunk infos, the bag header says " +
                 std::to_string(connection_count) + " and " + std::to_string(chunk_count));
  for (const auto& [at, id] : used_connections)
    if (connections.count(id) == 0)
      bag.fail(at, "connection " + std::to_string(id) + " is used but never defined");
}

// A run opens its bag several times (topics, IMU, images, ground truth); the
// walk reads every record header, so a file that passed, unchanged since
// (size and modification time), is not walked again.
void check_ros_bag_structure(const std::string& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  const auto modified = std::filesystem::last_write_time(path, ec);
  using Key = std::tuple<std::string, std::uintmax_t, long long>;
  const Key key{path, size, static_cast<long long>(modified.time_since_epoch().count())};
  static std::mutex mutex;
  static std::set<Key> passed;
  if (!ec) {
    const std::lock_guard<std::mutex> lock(mutex);
    if (passed.count(key) > 0) return;
  }
  walk_ros_bag(path);
  if (!ec) {
    const std::lock_guard<std::mutex> lock(mutex);
    passed.insert(key);
  }
}

}  // namespace fmc
