// MCAP reading against the format's 416 official conformance inputs
// (../shared/data/real/ros2/mcap_conformance: every record kind, with and
// without chunks, indexes, statistics, summary offsets, padding): the walk
// gives exactly the records each expected JSON lists, in order, with their
// fields; the indexed message reading gives the walk's messages; and every
// cut of a file, or a flipped byte under a CRC, is a one-line InputError.
#include "frontends/mcap.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <sstream>

#include "core/error.hpp"
#include "frontends/mcap_writer.hpp"
#include "tests/support/hex.hpp"
#include "tests/support/json.hpp"
#include "tests/support/read_file.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

using test::Json;
namespace fs = std::filesystem;

const fs::path kConformance =
    fs::path(FMC_SHARED_DIR) / "data/real/ros2/mcap_conformance/tests/conformance/data";

Json number(std::uint64_t v) { return Json::string(std::to_string(v)); }
Json bytes(const mcap::Bytes& b) {
  std::vector<Json> v;
  for (const std::uint8_t x : b) v.push_back(number(x));
  return Json::list(std::move(v));
}
Json string_map(const std::map<std::string, std::string>& m) {
  std::map<std::string, Json> o;
  for (const auto& [k, v] : m) o[k] = Json::string(v);
  return Json::dict(std::move(o));
}
Json id_map(const std::map<std::uint16_t, std::uint64_t>& m) {
  std::map<std::string, Json> o;
  for (const auto& [k, v] : m) o[std::to_string(k)] = number(v);
  return Json::dict(std::move(o));
}

// The conformance runners' form: {"type", "fields": [[name, value], ...]}
// sorted by field name. Chunks and message indexes are not listed (a walk
// shows what the chunks hold); an attachment's CRC is checked, not listed.
std::optional<Json> conformance_json(const mcap::Record& r) {
  using namespace mcap;
  std::map<std::string, Json> f;
  const RecordBody& b = r.body;
  if (const auto* x = std::get_if<Header>(&b)) {
    f = {{"profile", Json::string(x->profile)}, {"library", Json::string(x->library)}};
  } else if (const auto* x = std::get_if<Footer>(&b)) {
    f = {{"summary_start", number(x->summary_start)},
         {"summary_offset_start", number(x->summary_offset_start)},
         {"summary_crc", number(x->summary_crc)}};
  } else if (const auto* x = std::get_if<Schema>(&b)) {
    f = {{"id", number(x->id)},
         {"name", Json::string(x->name)},
         {"encoding", Json::string(x->encoding)},
         {"data", bytes(x->data)}};
  } else if (const auto* x = std::get_if<Channel>(&b)) {
    f = {{"id", number(x->id)},
         {"schema_id", number(x->schema_id)},
         {"topic", Json::string(x->topic)},
         {"message_encoding", Json::string(x->message_encoding)},
         {"metadata", string_map(x->metadata)}};
  } else if (const auto* x = std::get_if<Message>(&b)) {
    f = {{"channel_id", number(x->channel_id)},
         {"sequence", number(x->sequence)},
         {"log_time", number(x->log_time)},
         {"publish_time", number(x->publish_time)},
         {"data", bytes(x->data)}};
  } else if (const auto* x = std::get_if<ChunkIndex>(&b)) {
    f = {{"message_start_time", number(x->message_start_time)},
         {"message_end_time", number(x->message_end_time)},
         {"chunk_start_offset", number(x->chunk_start_offset)},
         {"chunk_length", number(x->chunk_length)},
         {"message_index_offsets", id_map(x->message_index_offsets)},
         {"message_index_length", number(x->message_index_length)},
         {"compression", Json::string(x->compression)},
         {"compressed_size", number(x->compressed_size)},
         {"uncompressed_size", number(x->uncompressed_size)}};
  } else if (const auto* x = std::get_if<Attachment>(&b)) {
    f = {{"log_time", number(x->log_time)},
         {"create_time", number(x->create_time)},
         {"name", Json::string(x->name)},
         {"media_type", Json::string(x->media_type)},
         {"data", bytes(x->data)}};
  } else if (const auto* x = std::get_if<AttachmentIndex>(&b)) {
    f = {{"offset", number(x->offset)},
         {"length", number(x->length)},
         {"log_time", number(x->log_time)},
         {"create_time", number(x->create_time)},
         {"data_size", number(x->data_size)},
         {"name", Json::string(x->name)},
         {"media_type", Json::string(x->media_type)}};
  } else if (const auto* x = std::get_if<Statistics>(&b)) {
    f = {{"message_count", number(x->message_count)},
         {"schema_count", number(x->schema_count)},
         {"channel_count", number(x->channel_count)},
         {"attachment_count", number(x->attachment_count)},
         {"metadata_count", number(x->metadata_count)},
         {"chunk_count", number(x->chunk_count)},
         {"message_start_time", number(x->message_start_time)},
         {"message_end_time", number(x->message_end_time)},
         {"channel_message_counts", id_map(x->channel_message_counts)}};
  } else if (const auto* x = std::get_if<Metadata>(&b)) {
    f = {{"name", Json::string(x->name)}, {"metadata", string_map(x->metadata)}};
  } else if (const auto* x = std::get_if<MetadataIndex>(&b)) {
    f = {{"offset", number(x->offset)},
         {"length", number(x->length)},
         {"name", Json::string(x->name)}};
  } else if (const auto* x = std::get_if<SummaryOffset>(&b)) {
    f = {{"group_opcode", number(x->group_opcode)},
         {"group_start", number(x->group_start)},
         {"group_length", number(x->group_length)}};
  } else if (const auto* x = std::get_if<DataEnd>(&b)) {
    f = {{"data_section_crc", number(x->data_section_crc)}};
  } else {
    return std::nullopt;  // Chunk, MessageIndex, private records
  }
  std::vector<Json> fields;
  for (auto& [name, value] : f) fields.push_back(Json::list({Json::string(name), value}));
  return Json::dict(
      {{"type", Json::string(record_type_name(b))}, {"fields", Json::list(std::move(fields))}});
}

std::vector<fs::path> conformance_inputs() {
  std::vector<fs::path> files;
  if (!fs::exists(kConformance)) return files;
  for (const auto& e : fs::recursive_directory_iterator(kConformance))
    if (e.path().extension() == ".mcap") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

TEST(Mcap, ReadsEveryConformanceInputAsItsExpectedRecords) {
  const auto files = conformance_inputs();
  if (files.empty()) GTEST_SKIP() << kConformance << " absent";
  EXPECT_EQ(files.size(), 416u);
  int passed = 0;
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.filename().string());
    const Json expected =
        test::parse_json(test::read_file(fs::path(file).replace_extension(".json")))["records"];
    std::vector<Json> got;
    try {
      mcap::McapReader reader(file.string());
      while (const auto r = reader.next())
        if (auto j = conformance_json(*r)) got.push_back(std::move(*j));
    } catch (const Error& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    ASSERT_EQ(got.size(), expected.array.size());
    bool same = true;
    for (std::size_t i = 0; i < got.size(); ++i) {
      if (got[i] != expected.array[i]) {
        ADD_FAILURE() << "record " << i << ":\n  read     " << got[i].dump() << "\n  expected "
                      << expected.array[i].dump();
        same = false;
        break;
      }
    }
    passed += same;
  }
  std::printf("MCAP conformance: %d of %zu inputs read as expected\n", passed, files.size());
}

// Indexed reading (through the summary's chunk index where there is one)
// gives the messages of the walk, in order, with their channels.
TEST(Mcap, IndexedMessagesAreTheWalksMessages) {
  const auto files = conformance_inputs();
  if (files.empty()) GTEST_SKIP() << kConformance << " absent";
  int indexed = 0;
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.filename().string());
    std::vector<std::tuple<std::string, std::uint64_t, mcap::Bytes>> walked, read;
    {
      mcap::McapReader reader(file.string());
      std::map<std::uint16_t, std::string> topics;
      while (const auto r = reader.next()) {
        if (const auto* c = std::get_if<mcap::Channel>(&r->body)) topics[c->id] = c->topic;
        if (const auto* m = std::get_if<mcap::Message>(&r->body))
          walked.emplace_back(topics.at(m->channel_id), m->log_time, m->data);
      }
    }
    mcap::McapReader reader(file.string());
    indexed += !reader.summary().chunk_indexes.empty();
    reader.messages([&](const mcap::ChannelMessage& m) {
      read.emplace_back(m.channel->topic, m.message->log_time, m.message->data);
    });
    EXPECT_EQ(read, walked);
  }
  EXPECT_GT(indexed, 100);
}

// Every cut of a chunked, indexed file (mid-record, mid-chunk, no footer,
// half the magic) is an InputError naming the file, never a crash or a
// silent end; so is a flipped byte under each CRC.
TEST(Mcap, CutOrCorruptFilesAreOneLineErrors) {
  const fs::path source = kConformance / "TenMessages/TenMessages-ch-chx-mx-st-sum.mcap";
  if (!fs::exists(source)) GTEST_SKIP() << source << " absent";
  const std::string full = test::read_file(source);
  const fs::path cut = test::temp_path("cut.mcap");
  const auto write = [&](const std::string& bytes) {
    std::ofstream out(cut, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  };
  std::optional<mcap::Footer> footer;
  std::optional<std::uint64_t> chunk_at;
  const auto read_all = [&]() {
    mcap::McapReader reader(cut.string());
    while (const auto r = reader.next()) {
      if (const auto* f = std::get_if<mcap::Footer>(&r->body)) footer = *f;
      if (std::holds_alternative<mcap::Chunk>(r->body) && !chunk_at) chunk_at = r->offset;
    }
  };
  write(full);
  ASSERT_NO_THROW(read_all());
  ASSERT_TRUE(footer && chunk_at && footer->summary_start > 0 && footer->summary_crc != 0);
  for (std::size_t n = 0; n < full.size(); ++n) {
    write(full.substr(0, n));
    try {
      read_all();
      ADD_FAILURE() << "a cut at " << n << " of " << full.size() << " bytes read without error";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(cut.string()), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  }
  // A byte in the chunk's first record (under the chunk's CRC) and one in
  // the summary (under the footer's).
  const std::size_t in_chunk = *chunk_at + 9 + 8 + 8 + 8 + 4 + 4 + 8 + 12;
  const std::size_t in_summary = footer->summary_start + 12;
  for (const std::size_t at : {in_chunk, in_summary}) {
    std::string flipped = full;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x01);
    write(flipped);
    try {
      read_all();
      ADD_FAILURE() << "a flipped byte at " << at << " read without error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("CRC mismatch"), std::string::npos) << e.what();
    }
  }
}

// Found by tests/fuzz/fuzz_mcap: a Footer whose summary_offset_start lies
// past the footer itself asked for a summary section of 2^64 bytes less a
// little (std::length_error, uncaught); a zstd chunk of a few bytes claiming
// 2 GB uncompressed allocated them. Each is an InputError naming the field.
TEST(Mcap, FuzzFoundHeadersAreOneLineErrors) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"summary_offset_start",
       "894d434150300d0a01080000000000000000000000000000000f040000000000000073c3faeb0b2e"
       "00000000000000000000000000000005000000000000000000000000000000000000000000000000"
       "000000000000000000000000000e11000000000000000b2600000000000000370000000000000002"
       "140000000000000026000000000000005d000000000000c33989a619894d434150300d0a"},
      {"uncompressed_size",
       "894d434150300d0a010800000000000000000000000000000006d500000000000000020095959595"
       "95959595959595959501954295800000000000959595950000000000400100000000000000000000"
       "00000000000000000000000000000000000000000000000000000000000000000000000000000000"
       "000000000000000089010000000000002d4d434150300d080a01000000009dc0e9b5021400000000"
       "00000002000d0a6d0300000000000000019595959595959595420100800000000095959595000000"
       "00004001000000000000000000000000000000000000000000000000000000000000000000000000"
       "000000000000000000000000000002032445330a1f04000000000000009dc0e9b50b2eec2d2d0040"
       "600000000000000000000106000000000000000000000000010000000000000000000046696c6501"
       "000050300d0a"}};
  for (const auto& [field, hex] : cases) {
    const std::vector<std::uint8_t> bytes = test::bytes_from_hex(hex);
    const fs::path path = test::temp_path("fuzz_" + field + ".mcap");
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
    try {
      mcap::McapReader reader(path.string());
      while (reader.next()) {
      }
      (void)reader.summary();
      ADD_FAILURE() << field << ": read without error";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path.string()), std::string::npos) << what;
      EXPECT_NE(what.find(field), std::string::npos) << what;
    }
  }
}

// Written with each compression and read back, walked and through the
// index: the same messages, in order, on the same channels and schemas, in
// several chunks (a message larger than a chunk among them).
TEST(Mcap, WrittenFilesReadBackIdentically) {
  std::mt19937_64 rng(7);
  struct Sent {
    std::uint16_t channel;
    std::uint64_t t;
    mcap::Bytes data;
  };
  std::vector<Sent> sent;
  for (int i = 0; i < 600; ++i) {
    const std::size_t size = i == 300 ? 70000 : rng() % 300;
    mcap::Bytes data(size);
    for (auto& b : data) b = static_cast<std::uint8_t>(rng() % 7);  // compressible
    sent.push_back({static_cast<std::uint16_t>(1 + i % 2), 1000u + 10u * i, std::move(data)});
  }
  for (const std::string compression : {"", "zstd", "lz4"}) {
    SCOPED_TRACE("compression '" + compression + "'");
    const std::string path = test::temp_path("round_trip_" + compression + ".mcap");
    mcap::McapWriterOptions options;
    options.compression = compression;
    options.chunk_bytes = 16384;
    {
      mcap::McapWriter writer(path, options);
      const auto schema = writer.add_schema("sensor_msgs/msg/Imu", "ros2msg", {'a', 'b'});
      EXPECT_EQ(writer.add_channel(schema, "/imu", "cdr", {{"offered_qos_profiles", ""}}), 1);
      EXPECT_EQ(writer.add_channel(0, "/raw", "cdr"), 2);
      for (const Sent& m : sent)
        writer.write(m.channel, m.t, m.t + 1, m.data.data(), m.data.size(), 3);
      writer.close();
    }
    for (const bool indexed : {false, true}) {
      SCOPED_TRACE(indexed ? "indexed" : "walked");
      std::vector<Sent> got;
      mcap::McapReader reader(path);
      const auto keep = [&](const mcap::ChannelMessage& m) {
        EXPECT_EQ(m.channel->topic, m.channel->id == 1 ? "/imu" : "/raw");
        EXPECT_EQ(m.schema != nullptr, m.channel->id == 1);
        if (m.schema) {
          EXPECT_EQ(m.schema->name, "sensor_msgs/msg/Imu");
        }
        EXPECT_EQ(m.message->publish_time, m.message->log_time + 1);
        got.push_back({m.channel->id, m.message->log_time, m.message->data});
      };
      if (indexed) {
        ASSERT_GT(reader.summary().chunk_indexes.size(), 5u);
        ASSERT_TRUE(reader.summary().statistics);
        EXPECT_EQ(reader.summary().statistics->message_count, sent.size());
        reader.messages(keep);
      } else {
        // The walk checks every CRC on the way.
        std::map<std::uint16_t, mcap::Channel> channels;
        std::map<std::uint16_t, mcap::Schema> schemas;
        while (const auto r = reader.next()) {
          if (const auto* c = std::get_if<mcap::Channel>(&r->body)) channels[c->id] = *c;
          if (const auto* s = std::get_if<mcap::Schema>(&r->body)) schemas[s->id] = *s;
          if (const auto* m = std::get_if<mcap::Message>(&r->body)) {
            const auto schema = schemas.find(channels.at(m->channel_id).schema_id);
            keep({&channels.at(m->channel_id), schema == schemas.end() ? nullptr : &schema->second,
                  m});
          }
        }
      }
      ASSERT_EQ(got.size(), sent.size());
      for (std::size_t i = 0; i < sent.size(); ++i) {
        EXPECT_EQ(got[i].channel, sent[i].channel) << i;
        EXPECT_EQ(got[i].t, sent[i].t) << i;
        EXPECT_EQ(got[i].data, sent[i].data) << i;
      }
    }
  }
}

// A chunk naming a compression the reader does not know, and compressed
// bytes that do not decompress, are errors naming the file and the chunk.
TEST(Mcap, UnknownOrBrokenCompressionIsAnError) {
  const std::string path = test::temp_path("compression.mcap");
  {
    mcap::McapWriterOptions options;
    options.compression = "zstd";
    mcap::McapWriter writer(path, options);
    const auto channel = writer.add_channel(0, "/t", "cdr");
    const mcap::Bytes data(1000, 5);
    writer.write(channel, 1, 1, data.data(), data.size());
    writer.close();
  }
  const std::string good = test::read_file(path);
  const auto read_with = [&](const std::string& bytes) {
    {
      std::ofstream out(path, std::ios::binary | std::ios::trunc);
      out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    }
    mcap::McapReader reader(path);
    while (reader.next()) {
    }
  };
  const std::size_t name = good.find("zstd");
  ASSERT_NE(name, std::string::npos);
  std::string renamed = good;
  renamed.replace(name, 4, "bz2x");
  try {
    read_with(renamed);
    ADD_FAILURE() << "an unknown compression read without error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown compression 'bz2x'"), std::string::npos)
        << e.what();
  }
  std::string garbled = good;
  garbled[name + 4 + 8 + 2] ^= 0x55;  // into the zstd frame header
  try {
    read_with(garbled);
    ADD_FAILURE() << "a broken zstd frame read without error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_THROW(mcap::McapWriter(path, {"ros2", "x", "bz2"}), Error);
}

}  // namespace
}  // namespace fmc
