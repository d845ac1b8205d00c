// MCAP container files (the ROS 2 default bag storage), read from the format's
// specification (../shared/reference/ros2/mcap/website/docs/spec/index.md):
//   <magic><Header><data section>[<summary>][<summary offsets>]<Footer><magic>
// every record <opcode u8><content length u64><content>, little endian.
// McapReader walks the records in file order (the streamed reading), chunks
// opened in place (uncompressed, zstd or lz4 frames), and checks every CRC the
// file carries: a chunk's uncompressed records, an attachment, the data
// section (DataEnd) and the summary (Footer). McapReader::messages() reads the
// messages through the summary's chunk index when there is one, else by the
// linear walk. Malformed input is an InputError naming the file and the byte
// offset; fields after the known ones (records extended by a later writer,
// padding) are skipped, as the specification asks.
#pragma once

#include <cstdint>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace fmc::mcap {

using Bytes = std::vector<std::uint8_t>;

struct Header {
  std::string profile, library;
};
struct Footer {
  std::uint64_t summary_start = 0, summary_offset_start = 0;
  std::uint32_t summary_crc = 0;
};
struct Schema {
  std::uint16_t id = 0;
  std::string name, encoding;
  Bytes data;
};
struct Channel {
  std::uint16_t id = 0, schema_id = 0;
  std::string topic, message_encoding;
  std::map<std::string, std::string> metadata;
};
struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0, publish_time = 0;
  Bytes data;
};
// The chunk's header fields; its records follow it in the walk.
struct Chunk {
  std::uint64_t message_start_time = 0, message_end_time = 0, uncompressed_size = 0;
  std::uint32_t uncompressed_crc = 0;
  std::string compression;
  std::uint64_t compressed_size = 0;
};
struct MessageIndex {
  std::uint16_t channel_id = 0;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> records;  // log time, offset in the chunk
};
struct ChunkIndex {
  std::uint64_t message_start_time = 0, message_end_time = 0, chunk_start_offset = 0,
                chunk_length = 0;
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  std::uint64_t message_index_length = 0;
  std::string compression;
  std::uint64_t compressed_size = 0, uncompressed_size = 0;
};
struct Attachment {
  std::uint64_t log_time = 0, create_time = 0;
  std::string name, media_type;
  Bytes data;
  std::uint32_t crc = 0;
};
struct AttachmentIndex {
  std::uint64_t offset = 0, length = 0, log_time = 0, create_time = 0, data_size = 0;
  std::string name, media_type;
};
struct Statistics {
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0, attachment_count = 0, metadata_count = 0, chunk_count = 0;
  std::uint64_t message_start_time = 0, message_end_time = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};
struct Metadata {
  std::string name;
  std::map<std::string, std::string> metadata;
};
struct MetadataIndex {
  std::uint64_t offset = 0, length = 0;
  std::string name;
};
struct SummaryOffset {
  std::uint8_t group_opcode = 0;
  std::uint64_t group_start = 0, group_length = 0;
};
struct DataEnd {
  std::uint32_t data_section_crc = 0;
};
// A private (0x80-0xFF) or future record: skipped, its opcode kept.
struct OtherRecord {
  std::uint8_t opcode = 0;
};

using RecordBody = std::variant<Header, Footer, Schema, Channel, Message, Chunk, MessageIndex,
                                ChunkIndex, Attachment, AttachmentIndex, Statistics, Metadata,
                                MetadataIndex, SummaryOffset, DataEnd, OtherRecord>;

struct Record {
  std::uint64_t offset = 0;  // in the file; in a chunk, of the chunk record
  bool in_chunk = false;
  RecordBody body;
};

// A message with the channel and schema it was written on.
struct ChannelMessage {
  const Channel* channel = nullptr;
  const Schema* schema = nullptr;  // null: the channel has no schema
  const Message* message = nullptr;
};

class McapReader {
 public:
  // Opens `path` and checks the leading magic.
  explicit McapReader(std::string path);

  // The next record in file order (chunks' records after their Chunk), or
  // nothing after the Footer and the trailing magic.
  std::optional<Record> next();

  // Every message in log-time order of the chunks (file order without a chunk
  // index), with its channel and schema. Uses the summary's chunk index when
  // the file has one, else walks the file from the start.
  void messages(const std::function<void(const ChannelMessage&)>& visit);

  // The summary's records (empty when the file has none), read from the
  // footer without walking the data section.
  struct Summary {
    std::map<std::uint16_t, Schema> schemas;
    std::map<std::uint16_t, Channel> channels;
    std::vector<ChunkIndex> chunk_indexes;
    std::optional<Statistics> statistics;
    bool present = false;
  };
  const Summary& summary();
  // The message index records after an indexed chunk (empty when the chunk
  // index lists none).
  std::vector<MessageIndex> message_indexes(const ChunkIndex& chunk);

  const std::string& path() const { return path_; }
  std::uint64_t size() const { return size_; }

 private:
  // Reads `n` bytes at the current top-level position (CRC'd while in the
  // data section).
  void read_exact(void* out, std::uint64_t n, std::uint64_t at, const char* what);
  std::string where(std::uint64_t offset) const;
  Record parse(std::uint8_t opcode, const Bytes& content, std::uint64_t offset,
               bool in_chunk) const;
  Record parse(std::uint8_t opcode, const std::uint8_t* content, std::uint64_t size,
               std::uint64_t offset, bool in_chunk) const;
  Bytes decompress(const Chunk& chunk, const std::uint8_t* records, std::uint64_t size,
                   std::uint64_t offset) const;
  void read_summary();

  std::string path_;
  std::ifstream file_;
  std::uint64_t size_ = 0;
  std::uint64_t position_ = 0;  // of the next top-level record
  bool in_data_section_ = true, done_ = false;
  std::uint32_t data_crc_ = 0;  // of the file's bytes before the DataEnd record
  // The open chunk's uncompressed records and the next record in them.
  Bytes chunk_records_;
  std::uint64_t chunk_position_ = 0, chunk_offset_ = 0;
  std::optional<Summary> summary_;
};

// The record's type name as the MCAP specification spells it ("Message").
std::string record_type_name(const RecordBody& body);

}  // namespace fmc::mcap
