#include "frontends/mcap.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <memory>
#include <tuple>

#include "core/crc32.hpp"
#include "core/error.hpp"
#include "frontends/mcap_format.hpp"

namespace fmc::mcap {

namespace {

// Bounds-checked reading of one record's fields.
class Fields {
 public:
  Fields(const std::uint8_t* content, std::uint64_t size, std::string where, const char* record)
      : data_(content), size_(size), where_(std::move(where)), record_(record) {}
  Fields(const Bytes& content, std::string where, const char* record)
      : Fields(content.data(), content.size(), std::move(where), record) {}

  template <typename T>
  T integer(const char* field) {
    need(sizeof(T), field);
    const T v = static_cast<T>(little_endian(data_ + at_, static_cast<int>(sizeof(T))));
    at_ += sizeof(T);
    return v;
  }
  std::string string(const char* field) {
    const std::uint64_t n = integer<std::uint32_t>(field);
    need(n, field);
    std::string s(reinterpret_cast<const char*>(data_ + at_), n);
    at_ += n;
    return s;
  }
  template <typename Length>
  Bytes bytes(const char* field) {
    const std::uint64_t n = integer<Length>(field);
    return take(n, field);
  }
  // The next n bytes in place (valid while the content is).
  const std::uint8_t* view(std::uint64_t n, const char* field) {
    need(n, field);
    const std::uint8_t* p = data_ + at_;
    at_ += n;
    return p;
  }
  Bytes take(std::uint64_t n, const char* field) {
    need(n, field);
    Bytes b(data_ + at_, data_ + at_ + n);
    at_ += n;
    return b;
  }
  Bytes rest() { return take(size_ - at_, "data"); }
  std::map<std::string, std::string> string_map(const char* field) {
    std::map<std::string, std::string> m;
    const std::uint64_t end = map_end(field);
    while (at_ < end) {
      std::string key = string(field);
      m[std::move(key)] = string(field);
    }
    if (at_ != end) fail(field, "entries overrun the map's length");
    return m;
  }
  std::map<std::uint16_t, std::uint64_t> id_map(const char* field) {
    std::map<std::uint16_t, std::uint64_t> m;
    const std::uint64_t end = map_end(field);
    while (at_ < end) {
      const auto key = integer<std::uint16_t>(field);
      m[key] = integer<std::uint64_t>(field);
    }
    if (at_ != end) fail(field, "entries overrun the map's length");
    return m;
  }
  std::vector<std::pair<std::uint64_t, std::uint64_t>> time_offsets(const char* field) {
    std::vector<std::pair<std::uint64_t, std::uint64_t>> v;
    const std::uint64_t end = map_end(field);
    while (at_ < end) {
      const auto t = integer<std::uint64_t>(field);
      v.emplace_back(t, integer<std::uint64_t>(field));
    }
    if (at_ != end) fail(field, "entries overrun the array's length");
    return v;
  }
  std::uint64_t at() const { return at_; }

  [[noreturn]] void fail(const char* field, const std::string& what) const {
    throw InputError(where_ + ": " + record_ + " record, field '" + field + "': " + what);
  }

 private:
  std::uint64_t map_end(const char* field) {
    const std::uint64_t n = integer<std::uint32_t>(field);
    need(n, field);
    return at_ + n;
  }
  void need(std::uint64_t n, const char* field) const {
    if (n > size_ - at_)
      fail(field, "needs " + std::to_string(n) + " bytes, the record has " +
                      std::to_string(size_ - at_) + " left");
  }
  const std::uint8_t* data_;
  std::uint64_t size_, at_ = 0;
  std::string where_;
  const char* record_;
};

struct Lz4Context {
  LZ4F_dctx* ctx = nullptr;
  Lz4Context() {
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) ctx = nullptr;
  }
  ~Lz4Context() {
    if (ctx) LZ4F_freeDecompressionContext(ctx);
  }
  Lz4Context(const Lz4Context&) = delete;
  Lz4Context& operator=(const Lz4Context&) = delete;
};

}  // namespace

std::string record_type_name(const RecordBody& body) {
  static const char* const kNames[] = {
      "Header",        "Footer",        "Schema",     "Channel",         "Message",    "Chunk",
      "MessageIndex",  "ChunkIndex",    "Attachment", "AttachmentIndex", "Statistics", "Metadata",
      "MetadataIndex", "SummaryOffset", "DataEnd",    "Unknown"};
  return kNames[body.index()];
}

McapReader::McapReader(std::string path) : path_(std::move(path)) {
  file_.open(path_, std::ios::binary);
  if (!file_) throw InputError(path_ + ": cannot open");
  file_.seekg(0, std::ios::end);
  size_ = static_cast<std::uint64_t>(file_.tellg());
  std::array<std::uint8_t, 8> magic{};
  if (size_ < magic.size()) throw InputError(path_ + ": not an MCAP file (shorter than its magic)");
  read_exact(magic.data(), magic.size(), 0, "magic");
  if (magic != kMagic) throw InputError(path_ + ": not an MCAP file (no MCAP0 magic at byte 0)");
  data_crc_ = crc32(magic.data(), magic.size());
  position_ = magic.size();
}

std::string McapReader::where(std::uint64_t offset) const {
  return path_ + ": byte " + std::to_string(offset);
}

void McapReader::read_exact(void* out, std::uint64_t n, std::uint64_t at, const char* what) {
  if (at > size_ || n > size_ - at)
    throw InputError(where(at) + ": the file ends (at " + std::to_string(size_) +
                     " bytes) inside the " + what);
  file_.clear();
  file_.seekg(static_cast<std::streamoff>(at));
  file_.read(static_cast<char*>(out), static_cast<std::streamsize>(n));
  if (static_cast<std::uint64_t>(file_.gcount()) != n)
    throw InputError(where(at) + ": read error in the " + std::string(what));
}

Bytes McapReader::decompress(const Chunk& chunk, const std::uint8_t* records, std::uint64_t size,
                             std::uint64_t offset) const {
  if (chunk.compression.empty()) {
    if (size != chunk.uncompressed_size)
      throw InputError(where(offset) + ": Chunk record: " + std::to_string(size) +
                       " bytes of records, uncompressed_size says " +
                       std::to_string(chunk.uncompressed_size));
    return Bytes(records, records + size);
  }
  // Refuse sizes no real chunk has before allocating them: past 16 GiB, or
  // more than the format can expand `size` bytes to (zstd: a 4-byte RLE
  // block is at most 128 KiB; lz4: a match costs a byte per 255 of length).
  constexpr std::uint64_t kMaxChunk = std::uint64_t{1} << 34;  // 16 GiB
  const std::uint64_t max_ratio = chunk.compression == "zstd" ? 32768 : 256;
  if (chunk.uncompressed_size > kMaxChunk ||
      chunk.uncompressed_size > max_ratio * size + (std::uint64_t{1} << 17))
    throw InputError(where(offset) + ": Chunk record: uncompressed_size " +
                     std::to_string(chunk.uncompressed_size) + " is implausible for " +
                     std::to_string(size) + " bytes of " + chunk.compression);
  Bytes out(chunk.uncompressed_size);
  if (chunk.compression == "zstd") {
    const std::size_t n = ZSTD_decompress(out.data(), out.size(), records, size);
    if (ZSTD_isError(n))
      throw InputError(where(offset) + ": Chunk record: zstd: " + ZSTD_getErrorName(n));
    if (n != out.size())
      throw InputError(where(offset) + ": Chunk record: zstd gave " + std::to_string(n) +
                       " bytes, uncompressed_size says " + std::to_string(out.size()));
    return out;
  }
  if (chunk.compression == "lz4") {
    const Lz4Context context;
    if (!context.ctx) throw InputError(where(offset) + ": Chunk record: no lz4 context");
    std::size_t produced = 0, consumed = 0, hint = 1;
    while (hint != 0 && consumed < size) {
      std::size_t dst = out.size() - produced, src = size - consumed;
      hint = LZ4F_decompress(context.ctx, out.data() + produced, &dst, records + consumed, &src,
                             nullptr);
      if (LZ4F_isError(hint))
        throw InputError(where(offset) + ": Chunk record: lz4: " + LZ4F_getErrorName(hint));
      if (dst == 0 && src == 0) break;
      produced += dst;
      consumed += src;
    }
    if (hint != 0 || produced != out.size())
      throw InputError(where(offset) + ": Chunk record: lz4 gave " + std::to_string(produced) +
                       " bytes" + (hint != 0 ? " (frame incomplete)" : "") +
                       ", uncompressed_size says " + std::to_string(out.size()));
    return out;
  }
  throw InputError(where(offset) + ": Chunk record: unknown compression '" + chunk.compression +
                   "' (expected '', zstd or lz4)");
}

Record McapReader::parse(const std::uint8_t opcode, const Bytes& content,
                         const std::uint64_t offset, const bool in_chunk) const {
  return parse(opcode, content.data(), content.size(), offset, in_chunk);
}

// One case per record type of the MCAP specification (Header to DataEnd),
// each reading its fields in the specification's order: one switch to read
// beside the specification, over the layout's 120 lines for that reason.
Record McapReader::parse(const std::uint8_t opcode, const std::uint8_t* data,
                         const std::uint64_t size, const std::uint64_t offset,
                         const bool in_chunk) const {
  Record r;
  r.offset = offset;
  r.in_chunk = in_chunk;
  const std::string at = in_chunk ? where(offset) + " (in the chunk)" : where(offset);
  switch (opcode) {
    case kHeader: {
      Fields f(data, size, at, "Header");
      Header h;
      h.profile = f.string("profile");
      h.library = f.string("library");
      r.body = h;
      break;
    }
    case kFooter: {
      Fields f(data, size, at, "Footer");
      Footer h;
      h.summary_start = f.integer<std::uint64_t>("summary_start");
      h.summary_offset_start = f.integer<std::uint64_t>("summary_offset_start");
      h.summary_crc = f.integer<std::uint32_t>("summary_crc");
      r.body = h;
      break;
    }
    case kSchema: {
      Fields f(data, size, at, "Schema");
      Schema s;
      s.id = f.integer<std::uint16_t>("id");
      s.name = f.string("name");
      s.encoding = f.string("encoding");
      s.data = f.bytes<std::uint32_t>("data");
      r.body = std::move(s);
      break;
    }
    case kChannel: {
      Fields f(data, size, at, "Channel");
      Channel c;
      c.id = f.integer<std::uint16_t>("id");
      c.schema_id = f.integer<std::uint16_t>("schema_id");
      c.topic = f.string("topic");
      c.message_encoding = f.string("message_encoding");
      c.metadata = f.string_map("metadata");
      r.body = std::move(c);
      break;
    }
    case kMessage: {
      Fields f(data, size, at, "Message");
      Message m;
      m.channel_id = f.integer<std::uint16_t>("channel_id");
      m.sequence = f.integer<std::uint32_t>("sequence");
      m.log_time = f.integer<std::uint64_t>("log_time");
      m.publish_time = f.integer<std::uint64_t>("publish_time");
      m.data = f.rest();
      r.body = std::move(m);
      break;
    }
    case kMessageIndex: {
      Fields f(data, size, at, "MessageIndex");
      MessageIndex m;
      m.channel_id = f.integer<std::uint16_t>("channel_id");
      m.records = f.time_offsets("records");
      r.body = std::move(m);
      break;
    }
    case kChunkIndex: {
      Fields f(data, size, at, "ChunkIndex");
      ChunkIndex c;
      c.message_start_time = f.integer<std::uint64_t>("message_start_time");
      c.message_end_time = f.integer<std::uint64_t>("message_end_time");
      c.chunk_start_offset = f.integer<std::uint64_t>("chunk_start_offset");
      c.chunk_length = f.integer<std::uint64_t>("chunk_length");
      c.message_index_offsets = f.id_map("message_index_offsets");
      c.message_index_length = f.integer<std::uint64_t>("message_index_length");
      c.compression = f.string("compression");
      c.compressed_size = f.integer<std::uint64_t>("compressed_size");
      c.uncompressed_size = f.integer<std::uint64_t>("uncompressed_size");
      r.body = std::move(c);
      break;
    }
    case kAttachment: {
      Fields f(data, size, at, "Attachment");
      Attachment a;
      a.log_time = f.integer<std::uint64_t>("log_time");
      a.create_time = f.integer<std::uint64_t>("create_time");
      a.name = f.string("name");
      a.media_type = f.string("media_type");
      a.data = f.bytes<std::uint64_t>("data");
      const std::uint64_t covered = f.at();
      a.crc = f.integer<std::uint32_t>("crc");
      if (a.crc != 0) {
        const std::uint32_t actual = crc32(data, covered);
        if (actual != a.crc)
          throw InputError(at + ": Attachment record '" + a.name + "': CRC mismatch (file " +
                           std::to_string(a.crc) + ", computed " + std::to_string(actual) + ")");
      }
      r.body = std::move(a);
      break;
    }
    case kAttachmentIndex: {
      Fields f(data, size, at, "AttachmentIndex");
      AttachmentIndex a;
      a.offset = f.integer<std::uint64_t>("offset");
      a.length = f.integer<std::uint64_t>("length");
      a.log_time = f.integer<std::uint64_t>("log_time");
      a.create_time = f.integer<std::uint64_t>("create_time");
      a.data_size = f.integer<std::uint64_t>("data_size");
      a.name = f.string("name");
      a.media_type = f.string("media_type");
      r.body = std::move(a);
      break;
    }
    case kStatistics: {
      Fields f(data, size, at, "Statistics");
      Statistics s;
      s.message_count = f.integer<std::uint64_t>("message_count");
      s.schema_count = f.integer<std::uint16_t>("schema_count");
      s.channel_count = f.integer<std::uint32_t>("channel_count");
      s.attachment_count = f.integer<std::uint32_t>("attachment_count");
      s.metadata_count = f.integer<std::uint32_t>("metadata_count");
      s.chunk_count = f.integer<std::uint32_t>("chunk_count");
      s.message_start_time = f.integer<std::uint64_t>("message_start_time");
      s.message_end_time = f.integer<std::uint64_t>("message_end_time");
      s.channel_message_counts = f.id_map("channel_message_counts");
      r.body = std::move(s);
      break;
    }
    case kMetadata: {
      Fields f(data, size, at, "Metadata");
      Metadata m;
      m.name = f.string("name");
      m.metadata = f.string_map("metadata");
      r.body = std::move(m);
      break;
    }
    case kMetadataIndex: {
      Fields f(data, size, at, "MetadataIndex");
      MetadataIndex m;
      m.offset = f.integer<std::uint64_t>("offset");
      m.length = f.integer<std::uint64_t>("length");
      m.name = f.string("name");
      r.body = std::move(m);
      break;
    }
    case kSummaryOffset: {
      Fields f(data, size, at, "SummaryOffset");
      SummaryOffset s;
      s.group_opcode = f.integer<std::uint8_t>("group_opcode");
      s.group_start = f.integer<std::uint64_t>("group_start");
      s.group_length = f.integer<std::uint64_t>("group_length");
      r.body = s;
      break;
    }
    case kDataEnd: {
      Fields f(data, size, at, "DataEnd");
      r.body = DataEnd{f.integer<std::uint32_t>("data_section_crc")};
      break;
    }
    case 0x00:
      throw InputError(at + ": opcode 0 (not a record: the file is corrupt here)");
    default:
      r.body = OtherRecord{opcode};
  }
  return r;
}

std::optional<Record> McapReader::next() {
  // Inside a chunk: its next record.
  if (chunk_position_ < chunk_records_.size()) {
    const std::uint64_t left = chunk_records_.size() - chunk_position_;
    const std::uint8_t* p = chunk_records_.data() + chunk_position_;
    if (left < kRecordHeader)
      throw InputError(where(chunk_offset_) + ": Chunk record: " + std::to_string(left) +
                       " stray bytes after its last record");
    const std::uint64_t length = little_endian(p + 1, 8);
    if (length > left - kRecordHeader)
      throw InputError(where(chunk_offset_) + ": Chunk record: a record at " +
                       std::to_string(chunk_position_) + " in the chunk runs past its end");
    const std::uint8_t opcode = p[0];
    chunk_position_ += kRecordHeader + length;
    return parse(opcode, p + kRecordHeader, length, chunk_offset_, true);
  }
  if (done_) return std::nullopt;
  const std::uint64_t offset = position_;
  std::array<std::uint8_t, kRecordHeader> head{};
  if (size_ - position_ < kRecordHeader)
    throw InputError(where(offset) + ": the file ends (at " + std::to_string(size_) +
                     " bytes) before its Footer: truncated");
  read_exact(head.data(), head.size(), offset, "record header");
  const std::uint8_t opcode = head[0];
  const std::uint64_t length = little_endian(head.data() + 1, 8);
  if (length > size_ - offset - kRecordHeader)
    throw InputError(where(offset) + ": a record (opcode " + std::to_string(opcode) + ") of " +
                     std::to_string(length) + " bytes runs past the end of the file (" +
                     std::to_string(size_) + " bytes): truncated");
  Bytes content(length);
  read_exact(content.data(), length, offset + kRecordHeader, "record");
  position_ = offset + kRecordHeader + length;
  if (in_data_section_ && opcode != kDataEnd) {
    data_crc_ = crc32(head.data(), head.size(), data_crc_);
    data_crc_ = crc32(content.data(), content.size(), data_crc_);
  }
  if (opcode == kChunk) {
    Fields f(content, where(offset), "Chunk");
    Chunk c;
    c.message_start_time = f.integer<std::uint64_t>("message_start_time");
    c.message_end_time = f.integer<std::uint64_t>("message_end_time");
    c.uncompressed_size = f.integer<std::uint64_t>("uncompressed_size");
    c.uncompressed_crc = f.integer<std::uint32_t>("uncompressed_crc");
    c.compression = f.string("compression");
    c.compressed_size = f.integer<std::uint64_t>("records");
    const std::uint8_t* records = f.view(c.compressed_size, "records");
    chunk_records_ = decompress(c, records, c.compressed_size, offset);
    if (c.uncompressed_crc != 0) {
      const std::uint32_t actual = crc32(chunk_records_.data(), chunk_records_.size());
      if (actual != c.uncompressed_crc)
        throw InputError(where(offset) + ": Chunk record: CRC mismatch of its records (file " +
                         std::to_string(c.uncompressed_crc) + ", computed " +
                         std::to_string(actual) + ")");
    }
    chunk_position_ = 0;
    chunk_offset_ = offset;
    Record r;
    r.offset = offset;
    r.body = std::move(c);
    return r;
  }
  Record r = parse(opcode, content, offset, false);
  if (const auto* end = std::get_if<DataEnd>(&r.body)) {
    in_data_section_ = false;
    if (end->data_section_crc != 0 && end->data_section_crc != data_crc_)
      throw InputError(where(offset) + ": DataEnd record: data section CRC mismatch (file " +
                       std::to_string(end->data_section_crc) + ", computed " +
                       std::to_string(data_crc_) + ")");
  } else if (const auto* footer = std::get_if<Footer>(&r.body)) {
    std::array<std::uint8_t, 8> magic{};
    read_exact(magic.data(), magic.size(), position_, "trailing magic");
    if (magic != kMagic) throw InputError(where(position_) + ": no MCAP magic after the Footer");
    if (footer->summary_crc != 0) {
      // From the summary (or, without one, the summary offsets, or the
      // footer itself) through the footer's summary_offset_start.
      const std::uint64_t from = footer->summary_start != 0          ? footer->summary_start
                                 : footer->summary_offset_start != 0 ? footer->summary_offset_start
                                                                     : offset;
      const std::uint64_t to = offset + kRecordHeader + 16;
      if (from > to)
        throw InputError(where(offset) + ": Footer record: summary_start " + std::to_string(from) +
                         " is after the footer");
      Bytes covered(to - from);
      read_exact(covered.data(), covered.size(), from, "summary");
      const std::uint32_t actual = crc32(covered.data(), covered.size());
      if (actual != footer->summary_crc)
        throw InputError(where(offset) + ": Footer record: summary CRC mismatch (file " +
                         std::to_string(footer->summary_crc) + ", computed " +
                         std::to_string(actual) + ")");
    }
    done_ = true;
  }
  return r;
}

}  // namespace fmc::mcap
