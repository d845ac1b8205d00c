// Writes MCAP files (frontends/mcap.hpp has the format): Schema, Channel and
// Message records in chunks (uncompressed, zstd or lz4 frames) each followed
// by its message indexes, then DataEnd with the data section's CRC, a summary
// (schemas, channels, statistics, chunk indexes) with summary offsets, and
// the Footer with the summary's CRC: what rosbag2's MCAP storage writes, so
// that indexed readers find every message.
#pragma once

#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "frontends/mcap.hpp"

namespace fmc::mcap {

struct McapWriterOptions {
  std::string profile = "ros2";
  std::string library = "fmc-svil";
  std::string compression = "zstd";                    // "", "zstd" or "lz4"
  std::uint64_t chunk_bytes = std::uint64_t{4} << 20;  // uncompressed records per chunk
  int zstd_level = 3;
};

class McapWriter {
 public:
  // Creates (or replaces) `path`; throws fmc::Error when it cannot.
  McapWriter(std::string path, McapWriterOptions options = {});
  // Unless close() ran, the file is finished here (errors then go unreported:
  // call close() to know the file is complete).
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // Returns the new schema's id (1, 2, ...).
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const Bytes& data);
  // Returns the new channel's id (1, 2, ...); schema_id 0: no schema.
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic,
                            const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  void write(std::uint16_t channel_id, std::uint64_t log_time, std::uint64_t publish_time,
             const std::uint8_t* data, std::size_t size, std::uint32_t sequence = 0);
  // Writes the last chunk, the summary and the footer, and closes the file;
  // throws fmc::Error when any of it could not be written.
  void close();

 private:
  void emit(const Bytes& bytes);  // to the file, into the data section's CRC
  void flush_chunk();

  std::string path_;
  McapWriterOptions options_;
  std::ofstream file_;
  std::uint64_t written_ = 0;
  std::uint32_t data_crc_ = 0;
  bool closed_ = false;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  // The open chunk: its records, time span and per-channel message offsets.
  Bytes chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::vector<ChunkIndex> chunk_indexes_;
  Statistics statistics_;
};

}  // namespace fmc::mcap
