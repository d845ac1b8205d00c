#include "frontends/rosbag2.hpp"

#include <sqlite3.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

#include "core/config.hpp"
#include "core/error.hpp"
#include "frontends/mcap.hpp"

namespace fmc {

namespace fs = std::filesystem;

namespace {

bool has_extension(const fs::path& p, const char* ext) { return p.extension() == ext; }

struct SqliteClose {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct SqliteFinalize {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using SqliteDb = std::unique_ptr<sqlite3, SqliteClose>;
using SqliteStatement = std::unique_ptr<sqlite3_stmt, SqliteFinalize>;

SqliteStatement prepare(sqlite3* db, const std::string& file, const std::string& sql) {
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &raw, nullptr) != SQLITE_OK) {
    const std::string why = sqlite3_errmsg(db);
    sqlite3_finalize(raw);
    throw InputError(file + ": " +
                     (why.find("not a database") != std::string::npos
                          ? "not an sqlite3 database (" + why + ")"
                          : "sqlite3: " + why + " (in '" + sql + "')"));
  }
  return SqliteStatement(raw);
}

std::string column_text(sqlite3_stmt* s, int i) {
  const unsigned char* t = sqlite3_column_text(s, i);
  return t ? reinterpret_cast<const char*>(t) : "";
}

}  // namespace

bool is_ros2_bag(const std::string& path) {
  const fs::path p(path);
  std::error_code ec;
  if (fs::is_directory(p, ec)) return fs::exists(p / "metadata.yaml", ec);
  return fs::is_regular_file(p, ec) && (has_extension(p, ".db3") || has_extension(p, ".mcap"));
}

Ros2BagReader::Ros2BagReader(const std::string& path) : path_(path) {
  const fs::path p(path);
  std::error_code ec;
  if (fs::is_directory(p, ec)) {
    const fs::path metadata = p / "metadata.yaml";
    if (!fs::exists(metadata, ec))
      throw InputError(path + ": a directory without metadata.yaml is not a rosbag2 bag");
    const ConfigNode root = ConfigNode::load_file(metadata.string());
    const ConfigNode info = root["rosbag2_bagfile_information"];
    storage_ = info.get_or<std::string>("storage_identifier", "");
    const ConfigNode paths = info["relative_file_paths"];
    if (!paths.is_sequence()) paths.fail("expected a list of the bag's files");
    for (const ConfigNode& entry : paths.elements()) {
      const fs::path relative(entry.as<std::string>());
      fs::path file = p / relative;
      // Bags of metadata version 2 name their files with the bag directory
      // as a prefix ("bag/bag_0.db3").
      if (!fs::exists(file, ec) && relative.has_parent_path())
        file = p / relative.lexically_relative(*relative.begin());
      if (!fs::exists(file, ec))
        entry.fail("names '" + relative.string() + "', which is not in " + path);
      files_.push_back(file.string());
    }
    if (storage_.empty() && !files_.empty())
      storage_ = has_extension(files_.front(), ".mcap") ? "mcap" : "sqlite3";
    if (storage_ != "sqlite3" && storage_ != "mcap")
      info["storage_identifier"].fail("'" + storage_ + "' is not a storage this reader knows " +
                                      "(sqlite3, mcap)");
  } else if (fs::is_regular_file(p, ec) && has_extension(p, ".db3")) {
    storage_ = "sqlite3";
    files_ = {path};
  } else if (fs::is_regular_file(p, ec) && has_extension(p, ".mcap")) {
    storage_ = "mcap";
    files_ = {path};
  } else {
    throw InputError(path + (fs::exists(p, ec) ? ": not a ROS 2 bag (a rosbag2 directory, .db3 "
                                                 "or .mcap)"
                                               : ": no such file or directory"));
  }
}

Ros2Topic* Ros2BagReader::topic(const std::string& name, const std::string& type,
                                const std::string& format) {
  for (const auto& t : topics_)
    if (t->name == name && t->type == type && t->serialization_format == format) return t.get();
  topics_.push_back(std::make_unique<Ros2Topic>(Ros2Topic{name, type, format, 0}));
  return topics_.back().get();
}

namespace {

// A topic's message count and time span, merged over files.
struct TopicSpan {
  std::uint64_t count = 0;
  std::int64_t first = 0, last = 0;
  void add(std::uint64_t n, std::int64_t from, std::int64_t to) {
    if (n == 0) return;
    first = count == 0 ? from : std::min(first, from);
    last = count == 0 ? to : std::max(last, to);
    count += n;
  }
};

// The file as an sqlite3 URI for reading. A bag recorded in WAL mode is
// otherwise given -shm and -wal files beside it, even read-only (and cannot
// be read where they cannot be made: a read-only medium); with no write-ahead
// log left beside it, its main file is all of it and is opened immutable (no
// files made, no locks). A log left by a recorder that did not finish is
// read through sqlite's usual path.
std::string sqlite_uri(const std::string& file) {
  std::error_code ec;
  const std::uintmax_t wal = fs::file_size(file + "-wal", ec);
  std::string uri = "file:";
  for (const unsigned char c : file) {
    if (std::isalnum(c) || c == '/' || c == '-' || c == '_' || c == '.' || c == '~') {
      uri += static_cast<char>(c);
    } else {
      char escaped[4];
      std::snprintf(escaped, sizeof escaped, "%%%02X", c);
      uri += escaped;
    }
  }
  return uri + (ec || wal == 0 ? "?immutable=1" : "?mode=ro");
}

// One sqlite3 file's messages by log time.
class SqliteFileCursor {
 public:
  SqliteFileCursor(const std::string& file, const std::set<std::string>& wanted,
                   const std::function<Ros2Topic*(const std::string&, const std::string&,
                                                  const std::string&)>& topic)
      : file_(file), wanted_(wanted) {
    sqlite3* raw = nullptr;
    const int opened = sqlite3_open_v2(sqlite_uri(file).c_str(), &raw,
                                       SQLITE_OPEN_READONLY | SQLITE_OPEN_URI, nullptr);
    db_.reset(raw);
    if (opened != SQLITE_OK)
      throw InputError(file + ": cannot open as sqlite3 (" +
                       (raw ? sqlite3_errmsg(raw) : "out of memory") + ")");
    // Which tables there are (a file that is not sqlite fails here).
    std::set<std::string> tables;
    {
      const auto s = prepare(db_.get(), file, "SELECT name FROM sqlite_master WHERE type='table'");
      int rc;
      while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) tables.insert(column_text(s.get(), 0));
      if (rc != SQLITE_DONE)
        throw InputError(file + ": not an sqlite3 database (" + sqlite3_errmsg(db_.get()) + ")");
    }
    for (const char* table : {"topics", "messages"})
      if (!tables.count(table))
        throw InputError(file + ": no '" + table + "' table: not a rosbag2 sqlite3 bag");
    {
      const auto s =
          prepare(db_.get(), file, "SELECT id, name, type, serialization_format FROM topics");
      while (sqlite3_step(s.get()) == SQLITE_ROW)
        by_id_[sqlite3_column_int64(s.get(), 0)] =
            topic(column_text(s.get(), 1), column_text(s.get(), 2), column_text(s.get(), 3));
    }
    rows_ = prepare(db_.get(), file,
                    "SELECT id, topic_id, timestamp, data FROM messages ORDER BY timestamp, id");
  }

  // Messages per topic with their first and last times, counted by sqlite.
  std::map<Ros2Topic*, TopicSpan> counts() {
    std::map<Ros2Topic*, TopicSpan> out;
    const auto s = prepare(db_.get(), file_,
                           "SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) FROM "
                           "messages GROUP BY topic_id");
    while (sqlite3_step(s.get()) == SQLITE_ROW) {
      const auto t = by_id_.find(sqlite3_column_int64(s.get(), 0));
      if (t == by_id_.end())
        throw InputError(file_ + ": messages of topic_id " +
                         std::to_string(sqlite3_column_int64(s.get(), 0)) +
                         ", which is not in the topics table");
      out[t->second].add(static_cast<std::uint64_t>(sqlite3_column_int64(s.get(), 1)),
                         sqlite3_column_int64(s.get(), 2), sqlite3_column_int64(s.get(), 3));
    }
    return out;
  }

  std::optional<Ros2Message> next() {
    int rc;
    while ((rc = sqlite3_step(rows_.get())) == SQLITE_ROW) {
      sqlite3_stmt* s = rows_.get();
      const std::int64_t row = sqlite3_column_int64(s, 0);
      const auto t = by_id_.find(sqlite3_column_int64(s, 1));
      if (t == by_id_.end())
        throw InputError(file_ + ": messages row " + std::to_string(row) + ": topic_id " +
                         std::to_string(sqlite3_column_int64(s, 1)) +
                         " is not in the topics table");
      if (!wanted_.empty() && !wanted_.count(t->second->name)) continue;
      Ros2Message m;
      m.topic = t->second;
      m.log_time = sqlite3_column_int64(s, 2);
      m.data = static_cast<const std::uint8_t*>(sqlite3_column_blob(s, 3));
      m.size = static_cast<std::size_t>(sqlite3_column_bytes(s, 3));
      m.file = &file_;
      return m;
    }
    if (rc != SQLITE_DONE)
      throw InputError(file_ + ": sqlite3 read error in the messages table (" +
                       sqlite3_errmsg(db_.get()) + ")");
    return std::nullopt;
  }

 private:
  std::string file_;
  const std::set<std::string>& wanted_;
  SqliteDb db_;
  std::map<std::int64_t, Ros2Topic*> by_id_;
  SqliteStatement rows_;
};

// One MCAP file's messages as its records come.
class McapFileCursor {
 public:
  McapFileCursor(const std::string& file, const std::set<std::string>& wanted,
                 const std::function<Ros2Topic*(const std::string&, const std::string&,
                                                const std::string&)>& topic)
      : file_(file), wanted_(wanted), topic_(topic), reader_(file) {}

  std::optional<Ros2Message> next() {
    while (auto r = reader_.next()) {
      if (auto* s = std::get_if<mcap::Schema>(&r->body)) {
        if (s->id != 0) schemas_[s->id] = s->name;
      } else if (auto* c = std::get_if<mcap::Channel>(&r->body)) {
        const auto schema = schemas_.find(c->schema_id);
        channels_[c->id] =
            topic_(c->topic, schema == schemas_.end() ? "" : schema->second, c->message_encoding);
      } else if (auto* m = std::get_if<mcap::Message>(&r->body)) {
        const auto channel = channels_.find(m->channel_id);
        if (channel == channels_.end())
          throw InputError(file_ + ": byte " + std::to_string(r->offset) +
                           ": a message on channel " + std::to_string(m->channel_id) +
                           ", which no Channel record defines");
        if (!wanted_.empty() && !wanted_.count(channel->second->name)) continue;
        current_ = std::move(*m);
        Ros2Message out;
        out.topic = channel->second;
        out.log_time = static_cast<std::int64_t>(current_.log_time);
        out.publish_time = static_cast<std::int64_t>(current_.publish_time);
        out.sequence = current_.sequence;
        out.data = current_.data.data();
        out.size = current_.data.size();
        out.file = &file_;
        return out;
      }
    }
    return std::nullopt;
  }

 private:
  std::string file_;
  const std::set<std::string>& wanted_;
  std::function<Ros2Topic*(const std::string&, const std::string&, const std::string&)> topic_;
  mcap::McapReader reader_;
  std::map<std::uint16_t, std::string> schemas_;
  std::map<std::uint16_t, Ros2Topic*> channels_;
  mcap::Message current_;
};

}  // namespace

class Ros2BagReader::FilesCursor final : public Ros2MessageCursor {
 public:
  FilesCursor(Ros2BagReader* bag, std::set<std::string> wanted)
      : bag_(bag), wanted_(std::move(wanted)) {}

  std::optional<Ros2Message> next() override {
    while (true) {
      if (sqlite_)
        if (auto m = sqlite_->next()) return m;
      if (mcap_)
        if (auto m = mcap_->next()) return m;
      sqlite_.reset();
      mcap_.reset();
      if (next_file_ >= bag_->files_.size()) return std::nullopt;
      const std::string& file = bag_->files_[next_file_++];
      const auto topic = [this](const std::string& n, const std::string& t, const std::string& f) {
        return bag_->topic(n, t, f);
      };
      if (has_extension(file, ".mcap")) {
        mcap_ = std::make_unique<McapFileCursor>(file, wanted_, topic);
      } else {
        sqlite_ = std::make_unique<SqliteFileCursor>(file, wanted_, topic);
      }
    }
  }

 private:
  Ros2BagReader* bag_;
  std::set<std::string> wanted_;
  std::size_t next_file_ = 0;
  std::unique_ptr<SqliteFileCursor> sqlite_;
  std::unique_ptr<McapFileCursor> mcap_;
};

std::unique_ptr<Ros2MessageCursor> Ros2BagReader::cursor(std::set<std::string> topics) {
  return std::make_unique<FilesCursor>(this, std::move(topics));
}

void Ros2BagReader::messages(const std::function<void(const Ros2Message&)>& visit,
                             const std::set<std::string>& topics) {
  const auto c = cursor(topics);
  while (const auto m = c->next()) visit(*m);
}

std::vector<Ros2Topic> Ros2BagReader::topics() {
  std::map<const Ros2Topic*, TopicSpan> spans;
  const auto topic = [this](const std::string& n, const std::string& t, const std::string& f) {
    return this->topic(n, t, f);
  };
  const std::set<std::string> all;
  for (const std::string& file : files_) {
    if (!has_extension(file, ".mcap")) {
      for (const auto& [t, span] : SqliteFileCursor(file, all, topic).counts())
        spans[t].add(span.count, span.first, span.last);
      continue;
    }
    // An indexed MCAP: counts and times from its message indexes, without
    // opening a chunk; otherwise a walk.
    mcap::McapReader reader(file);
    const auto& summary = reader.summary();
    bool indexed = !summary.chunk_indexes.empty();
    for (const auto& c : summary.chunk_indexes) indexed &= !c.message_index_offsets.empty();
    if (indexed) {
      const auto channel_topic = [&](std::uint16_t id) {
        const auto channel = summary.channels.find(id);
        if (channel == summary.channels.end())
          throw InputError(file + ": the index names channel " + std::to_string(id) +
                           ", which the summary does not list");
        const auto schema = summary.schemas.find(channel->second.schema_id);
        return topic(channel->second.topic,
                     schema == summary.schemas.end() ? "" : schema->second.name,
                     channel->second.message_encoding);
      };
      for (const auto& [id, channel] : summary.channels) channel_topic(id);
      for (const auto& chunk : summary.chunk_indexes)
        for (const mcap::MessageIndex& index : reader.message_indexes(chunk))
          for (const auto& [t, offset] : index.records)
            spans[channel_topic(index.channel_id)].add(1, static_cast<std::int64_t>(t),
                                                       static_cast<std::int64_t>(t));
      continue;
    }
    McapFileCursor walk(file, all, topic);
    while (const auto m = walk.next()) spans[m->topic].add(1, m->log_time, m->log_time);
  }
  std::vector<Ros2Topic> out;
  for (const auto& t : topics_) {
    out.push_back(*t);
    const TopicSpan& span = spans[t.get()];
    out.back().message_count = span.count;
    out.back().first_time = span.first;
    out.back().last_time = span.last;
  }
  return out;
}

}  // namespace fmc
