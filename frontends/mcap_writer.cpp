#include "frontends/mcap_writer.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <array>
#include <limits>

#include "core/crc32.hpp"
#include "core/error.hpp"
#include "frontends/mcap_format.hpp"

namespace fmc::mcap {

namespace {

// Little-endian serialization of the specification's field types.
class Out {
 public:
  template <typename T>
  Out& integer(T v) {
    for (std::size_t i = 0; i < sizeof(T); ++i)
      bytes.push_back(static_cast<std::uint8_t>(static_cast<std::uint64_t>(v) >> (8 * i)));
    return *this;
  }
  Out& string(const std::string& s) {
    integer(static_cast<std::uint32_t>(s.size()));
    bytes.insert(bytes.end(), s.begin(), s.end());
    return *this;
  }
  Out& raw(const std::uint8_t* data, std::size_t n) {
    bytes.insert(bytes.end(), data, data + n);
    return *this;
  }
  template <typename Length>
  Out& prefixed(const Bytes& b) {
    integer(static_cast<Length>(b.size()));
    return raw(b.data(), b.size());
  }
  Out& string_map(const std::map<std::string, std::string>& m) {
    Out entries;
    for (const auto& [k, v] : m) entries.string(k).string(v);
    return prefixed<std::uint32_t>(entries.bytes);
  }
  Out& id_map(const std::map<std::uint16_t, std::uint64_t>& m) {
    Out entries;
    for (const auto& [k, v] : m) entries.integer(k).integer(v);
    return prefixed<std::uint32_t>(entries.bytes);
  }
  Bytes bytes;
};

Bytes record(std::uint8_t opcode, const Bytes& content) {
  Out r;
  r.integer(opcode).integer(static_cast<std::uint64_t>(content.size()));
  r.raw(content.data(), content.size());
  return r.bytes;
}

Bytes schema_record(const Schema& s) {
  return record(
      kSchema,
      Out().integer(s.id).string(s.name).string(s.encoding).prefixed<std::uint32_t>(s.data).bytes);
}

Bytes channel_record(const Channel& c) {
  return record(kChannel, Out()
                              .integer(c.id)
                              .integer(c.schema_id)
                              .string(c.topic)
                              .string(c.message_encoding)
                              .string_map(c.metadata)
                              .bytes);
}

}  // namespace

McapWriter::McapWriter(std::string path, McapWriterOptions options)
    : path_(std::move(path)), options_(std::move(options)) {
  if (options_.compression != "" && options_.compression != "zstd" && options_.compression != "lz4")
    throw Error(path_ + ": MCAP compression '" + options_.compression +
                "' is not one of '', zstd, lz4");
  file_.open(path_, std::ios::binary | std::ios::trunc);
  if (!file_) throw Error(path_ + ": cannot create");
  emit(Bytes(kMagic.begin(), kMagic.end()));
  emit(record(kHeader, Out().string(options_.profile).string(options_.library).bytes));
}

McapWriter::~McapWriter() {
  if (closed_) return;
  try {
    close();
  } catch (const Error&) {
    // Unreported by design: close() is how a caller learns of it.
  }
}

void McapWriter::emit(const Bytes& bytes) {
  file_.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  if (!file_) throw Error(path_ + ": write failed at byte " + std::to_string(written_));
  data_crc_ = crc32(bytes.data(), bytes.size(), data_crc_);
  written_ += bytes.size();
}

std::uint16_t McapWriter::add_schema(const std::string& name, const std::string& encoding,
                                     const Bytes& data) {
  if (schemas_.size() >= std::numeric_limits<std::uint16_t>::max())
    throw Error(path_ + ": too many MCAP schemas");
  Schema s{static_cast<std::uint16_t>(schemas_.size() + 1), name, encoding, data};
  const Bytes r = schema_record(s);
  chunk_.insert(chunk_.end(), r.begin(), r.end());
  schemas_.push_back(std::move(s));
  ++statistics_.schema_count;
  return schemas_.back().id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, const std::string& topic,
                                      const std::string& message_encoding,
                                      const std::map<std::string, std::string>& metadata) {
  if (schema_id > schemas_.size())
    throw Error(path_ + ": no MCAP schema " + std::to_string(schema_id));
  if (channels_.size() >= std::numeric_limits<std::uint16_t>::max())
    throw Error(path_ + ": too many MCAP channels");
  Channel c{static_cast<std::uint16_t>(channels_.size() + 1), schema_id, topic, message_encoding,
            metadata};
  const Bytes r = channel_record(c);
  chunk_.insert(chunk_.end(), r.begin(), r.end());
  channels_.push_back(std::move(c));
  ++statistics_.channel_count;
  return channels_.back().id;
}

void McapWriter::write(std::uint16_t channel_id, std::uint64_t log_time, std::uint64_t publish_time,
                       const std::uint8_t* data, std::size_t size, std::uint32_t sequence) {
  if (closed_) throw Error(path_ + ": write after close");
  if (channel_id == 0 || channel_id > channels_.size())
    throw Error(path_ + ": no MCAP channel " + std::to_string(channel_id));
  const bool first_in_chunk = chunk_index_.empty();
  chunk_index_[channel_id].emplace_back(log_time, chunk_.size());
  Out m;
  m.integer(channel_id).integer(sequence).integer(log_time).integer(publish_time).raw(data, size);
  const Bytes r = record(kMessage, m.bytes);
  chunk_.insert(chunk_.end(), r.begin(), r.end());
  chunk_start_ = first_in_chunk ? log_time : std::min(chunk_start_, log_time);
  chunk_end_ = first_in_chunk ? log_time : std::max(chunk_end_, log_time);
  if (statistics_.message_count == 0) {
    statistics_.message_start_time = statistics_.message_end_time = log_time;
  } else {
    statistics_.message_start_time = std::min(statistics_.message_start_time, log_time);
    statistics_.message_end_time = std::max(statistics_.message_end_time, log_time);
  }
  ++statistics_.message_count;
  ++statistics_.channel_message_counts[channel_id];
  if (chunk_.size() >= options_.chunk_bytes) flush_chunk();
}

void McapWriter::flush_chunk() {
  if (chunk_.empty()) return;
  Bytes compressed;
  if (options_.compression == "zstd") {
    compressed.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n = ZSTD_compress(compressed.data(), compressed.size(), chunk_.data(),
                                        chunk_.size(), options_.zstd_level);
    if (ZSTD_isError(n)) throw Error(path_ + ": zstd: " + ZSTD_getErrorName(n));
    compressed.resize(n);
  } else if (options_.compression == "lz4") {
    compressed.resize(LZ4F_compressFrameBound(chunk_.size(), nullptr));
    const std::size_t n = LZ4F_compressFrame(compressed.data(), compressed.size(), chunk_.data(),
                                             chunk_.size(), nullptr);
    if (LZ4F_isError(n)) throw Error(path_ + ": lz4: " + LZ4F_getErrorName(n));
    compressed.resize(n);
  } else {
    compressed = chunk_;
  }
  const bool has_messages = !chunk_index_.empty();
  ChunkIndex index;
  index.message_start_time = has_messages ? chunk_start_ : 0;
  index.message_end_time = has_messages ? chunk_end_ : 0;
  index.chunk_start_offset = written_;
  index.compression = options_.compression;
  index.compressed_size = compressed.size();
  index.uncompressed_size = chunk_.size();
  Out c;
  c.integer(index.message_start_time)
      .integer(index.message_end_time)
      .integer(static_cast<std::uint64_t>(chunk_.size()))
      .integer(crc32(chunk_.data(), chunk_.size()))
      .string(options_.compression)
      .prefixed<std::uint64_t>(compressed);
  const Bytes chunk_record = record(kChunk, c.bytes);
  emit(chunk_record);
  index.chunk_length = chunk_record.size();
  const std::uint64_t indexes_start = written_;
  for (const auto& [channel, entries] : chunk_index_) {
    Out m;
    m.integer(channel);
    Out tuples;
    for (const auto& [t, offset] : entries) tuples.integer(t).integer(offset);
    m.prefixed<std::uint32_t>(tuples.bytes);
    index.message_index_offsets[channel] = written_;
    emit(record(kMessageIndex, m.bytes));
  }
  index.message_index_length = written_ - indexes_start;
  chunk_indexes_.push_back(std::move(index));
  ++statistics_.chunk_count;
  chunk_.clear();
  chunk_index_.clear();
}

void McapWriter::close() {
  if (closed_) return;
  closed_ = true;
  flush_chunk();
  emit(record(kDataEnd, Out().integer(data_crc_).bytes));
  // The summary, grouped by opcode, then an offset record per group.
  const std::uint64_t summary_start = written_;
  std::uint32_t summary_crc = 0;
  const auto emit_summary = [&](const Bytes& bytes) {
    emit(bytes);
    summary_crc = crc32(bytes.data(), bytes.size(), summary_crc);
  };
  std::vector<SummaryOffset> groups;
  const auto group = [&](std::uint8_t opcode, const std::vector<Bytes>& records) {
    if (records.empty()) return;
    SummaryOffset g{opcode, written_, 0};
    for (const Bytes& r : records) emit_summary(r);
    g.group_length = written_ - g.group_start;
    groups.push_back(g);
  };
  std::vector<Bytes> records;
  for (const Schema& s : schemas_) records.push_back(schema_record(s));
  group(kSchema, records);
  records.clear();
  for (const Channel& c : channels_) records.push_back(channel_record(c));
  group(kChannel, records);
  records = {record(kStatistics, Out()
                                     .integer(statistics_.message_count)
                                     .integer(statistics_.schema_count)
                                     .integer(statistics_.channel_count)
                                     .integer(statistics_.attachment_count)
                                     .integer(statistics_.metadata_count)
                                     .integer(statistics_.chunk_count)
                                     .integer(statistics_.message_start_time)
                                     .integer(statistics_.message_end_time)
                                     .id_map(statistics_.channel_message_counts)
                                     .bytes)};
  group(kStatistics, records);
  records.clear();
  for (const ChunkIndex& i : chunk_indexes_)
    records.push_back(record(kChunkIndex, Out()
                                              .integer(i.message_start_time)
                                              .integer(i.message_end_time)
                                              .integer(i.chunk_start_offset)
                                              .integer(i.chunk_length)
                                              .id_map(i.message_index_offsets)
                                              .integer(i.message_index_length)
                                              .string(i.compression)
                                              .integer(i.compressed_size)
                                              .integer(i.uncompressed_size)
                                              .bytes));
  group(kChunkIndex, records);
  const std::uint64_t summary_offset_start = written_;
  for (const SummaryOffset& g : groups)
    emit_summary(
        record(kSummaryOffset,
               Out().integer(g.group_opcode).integer(g.group_start).integer(g.group_length).bytes));
  // The footer's CRC covers the summary through its own summary_offset_start.
  Out footer_head;
  footer_head.integer(std::uint8_t{kFooter}).integer(kFooterContent);
  footer_head.integer(summary_start).integer(summary_offset_start);
  summary_crc = crc32(footer_head.bytes.data(), footer_head.bytes.size(), summary_crc);
  emit(footer_head.bytes);
  emit(Out().integer(summary_crc).bytes);
  emit(Bytes(kMagic.begin(), kMagic.end()));
  file_.close();
  if (!file_) throw Error(path_ + ": could not be closed (disk full?)");
}

}  // namespace fmc::mcap
