// The MCAP reader's summary section (schemas, channels, chunk indexes,
// statistics) and the message indexes it leads to, for reading by index.
#include <algorithm>
#include <array>
#include <map>

#include "core/error.hpp"
#include "frontends/mcap.hpp"
#include "frontends/mcap_format.hpp"

namespace fmc::mcap {

void McapReader::read_summary() {
  summary_ = Summary{};
  constexpr std::uint64_t kTail = kRecordHeader + kFooterContent + 8;
  if (size_ < 8 + kTail) throw InputError(path_ + ": too short for an MCAP file with a footer");
  const std::uint64_t footer_at = size_ - kTail;
  Bytes tail(kTail);
  read_exact(tail.data(), kTail, footer_at, "footer");
  if (!std::equal(kMagic.begin(), kMagic.end(), tail.end() - 8))
    throw InputError(where(size_) + " (the end): no MCAP magic (truncated, or not MCAP)");
  if (tail[0] != kFooter || little_endian(tail.data() + 1, 8) != kFooterContent)
    throw InputError(where(footer_at) + ": no Footer record before the trailing magic");
  const Record footer_record =
      parse(kFooter, Bytes(tail.begin() + kRecordHeader, tail.end() - 8), footer_at, false);
  const Footer& footer = std::get<Footer>(footer_record.body);
  if (footer.summary_start == 0) return;
  if (footer.summary_offset_start > footer_at)
    throw InputError(where(footer_at) + ": Footer record: summary_offset_start " +
                     std::to_string(footer.summary_offset_start) + " is outside the file");
  const std::uint64_t end =
      footer.summary_offset_start != 0 ? footer.summary_offset_start : footer_at;
  if (footer.summary_start < 8 || footer.summary_start > end)
    throw InputError(where(footer_at) + ": Footer record: summary_start " +
                     std::to_string(footer.summary_start) + " is outside the file");
  Bytes section(end - footer.summary_start);
  read_exact(section.data(), section.size(), footer.summary_start, "summary");
  summary_->present = true;
  std::uint64_t at = 0;
  while (at < section.size()) {
    if (section.size() - at < kRecordHeader)
      throw InputError(where(footer.summary_start + at) + ": a summary record is cut short");
    const std::uint64_t length = little_endian(section.data() + at + 1, 8);
    if (length > section.size() - at - kRecordHeader)
      throw InputError(where(footer.summary_start + at) +
                       ": a summary record runs past the summary");
    const Bytes content(section.begin() + static_cast<std::ptrdiff_t>(at + kRecordHeader),
                        section.begin() + static_cast<std::ptrdiff_t>(at + kRecordHeader + length));
    Record r = parse(section[at], content, footer.summary_start + at, false);
    if (auto* s = std::get_if<Schema>(&r.body)) {
      if (s->id != 0) summary_->schemas[s->id] = std::move(*s);
    } else if (auto* c = std::get_if<Channel>(&r.body)) {
      summary_->channels[c->id] = std::move(*c);
    } else if (auto* ci = std::get_if<ChunkIndex>(&r.body)) {
      summary_->chunk_indexes.push_back(std::move(*ci));
    } else if (auto* st = std::get_if<Statistics>(&r.body)) {
      summary_->statistics = std::move(*st);
    }
    at += kRecordHeader + length;
  }
}

const McapReader::Summary& McapReader::summary() {
  if (!summary_) read_summary();
  return *summary_;
}

std::vector<MessageIndex> McapReader::message_indexes(const ChunkIndex& chunk) {
  std::vector<MessageIndex> out;
  for (const auto& [channel, offset] : chunk.message_index_offsets) {
    std::array<std::uint8_t, kRecordHeader> head{};
    read_exact(head.data(), head.size(), offset, "message index");
    const std::uint64_t length = little_endian(head.data() + 1, 8);
    if (head[0] != kMessageIndex || length > size_ - offset - kRecordHeader)
      throw InputError(where(offset) + ": the chunk index's message index for channel " +
                       std::to_string(channel) + " is not a MessageIndex record");
    Bytes content(length);
    read_exact(content.data(), length, offset + kRecordHeader, "message index");
    Record r = parse(kMessageIndex, content, offset, false);
    out.push_back(std::move(std::get<MessageIndex>(r.body)));
  }
  return out;
}

void McapReader::messages(const std::function<void(const ChannelMessage&)>& visit) {
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  const auto deliver = [&](const Record& r) {
    if (const auto* s = std::get_if<Schema>(&r.body)) {
      if (s->id != 0) schemas[s->id] = *s;
    } else if (const auto* c = std::get_if<Channel>(&r.body)) {
      channels[c->id] = *c;
    } else if (const auto* m = std::get_if<Message>(&r.body)) {
      const auto channel = channels.find(m->channel_id);
      if (channel == channels.end())
        throw InputError(where(r.offset) + ": a message on channel " +
                         std::to_string(m->channel_id) + ", which no Channel record defines");
      const auto schema = schemas.find(channel->second.schema_id);
      visit({&channel->second, schema == schemas.end() ? nullptr : &schema->second, m});
    }
  };
  const Summary& s = summary();
  if (s.chunk_indexes.empty()) {
    McapReader walk(path_);
    while (const auto r = walk.next()) deliver(*r);
    return;
  }
  schemas = s.schemas;
  channels = s.channels;
  std::vector<ChunkIndex> order = s.chunk_indexes;
  std::stable_sort(order.begin(), order.end(), [](const ChunkIndex& a, const ChunkIndex& b) {
    return std::tie(a.message_start_time, a.chunk_start_offset) <
           std::tie(b.message_start_time, b.chunk_start_offset);
  });
  // Each chunk is read where the index says, by a reader of its own (this
  // one's walk is left where it is).
  McapReader reader(path_);
  reader.in_data_section_ = false;
  for (const ChunkIndex& index : order) {
    reader.position_ = index.chunk_start_offset;
    reader.done_ = false;
    const auto chunk = reader.next();
    if (!chunk || !std::holds_alternative<Chunk>(chunk->body))
      throw InputError(where(index.chunk_start_offset) +
                       ": the chunk index points at a record that is not a Chunk");
    while (reader.chunk_position_ < reader.chunk_records_.size()) deliver(*reader.next());
  }
}

}  // namespace fmc::mcap
