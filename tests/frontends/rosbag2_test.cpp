// ROS 2 bags: every .db3 and .mcap of ../shared/data/real/ros2 read to its
// end, each message's topic, log time, publish time (MCAP), size and CRC-32
// of its payload as the independent reader of `_oracle/` lists them; bag
// directories read through metadata.yaml (split bags in order); bad input
// is a one-line error naming the file.
#include "frontends/rosbag2.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "core/crc32.hpp"
#include "core/error.hpp"
#include "frontends/rosbag2_writer.hpp"
#include "tests/support/json.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

namespace fs = std::filesystem;

const fs::path kRos2 = fs::path(FMC_SHARED_DIR) / "data/real/ros2";

struct OracleRow {
  std::string topic;
  std::int64_t log_time = 0;
  std::optional<std::int64_t> publish_time;
  std::size_t size = 0;
  std::uint32_t crc = 0;
};

std::vector<OracleRow> read_oracle(const fs::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // index,topic,log_time_ns,publish_time_ns,sequence,size,crc32
  std::vector<OracleRow> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    if (cells.size() < 7) cells.resize(7);
    OracleRow r;
    r.topic = cells[1];
    r.log_time = std::stoll(cells[2]);
    if (!cells[3].empty()) r.publish_time = std::stoll(cells[3]);
    r.size = std::stoull(cells[5]);
    r.crc = static_cast<std::uint32_t>(std::stoull(cells[6]));
    rows.push_back(r);
  }
  return rows;
}

// (bag file, its oracle) for every file with one.
std::vector<std::pair<fs::path, fs::path>> oracle_bags() {
  std::vector<std::pair<fs::path, fs::path>> out;
  if (!fs::exists(kRos2)) return out;
  for (const auto& folder : fs::directory_iterator(kRos2)) {
    const fs::path oracle_root = folder.path() / "_oracle";
    if (!fs::exists(oracle_root)) continue;
    for (const auto& e : fs::recursive_directory_iterator(oracle_root)) {
      const std::string name = e.path().filename().string();
      const std::string suffix = ".messages.csv";
      if (name.size() <= suffix.size() ||
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
        continue;
      const fs::path relative = fs::relative(e.path(), oracle_root);
      const fs::path bag =
          folder.path() / relative.parent_path() / name.substr(0, name.size() - suffix.size());
      out.emplace_back(bag, e.path());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(Rosbag2, EveryRealBagReadsAsItsOracle) {
  const auto bags = oracle_bags();
  if (bags.empty()) GTEST_SKIP() << kRos2 << " absent";
  int db3 = 0, mcap = 0;
  std::size_t messages = 0;
  for (const auto& [bag, oracle] : bags) {
    SCOPED_TRACE(bag.string());
    ASSERT_TRUE(fs::exists(bag));
    const auto expected = read_oracle(oracle);
    std::vector<OracleRow> got;
    try {
      Ros2BagReader reader(bag.string());
      (reader.storage() == "mcap" ? mcap : db3) += 1;
      reader.messages([&](const Ros2Message& m) {
        got.push_back({m.topic->name, m.log_time, m.publish_time, m.size, crc32(m.data, m.size)});
      });
    } catch (const Error& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    ASSERT_EQ(got.size(), expected.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].topic, expected[i].topic) << "message " << i;
      EXPECT_EQ(got[i].log_time, expected[i].log_time) << "message " << i;
      EXPECT_EQ(got[i].publish_time, expected[i].publish_time) << "message " << i;
      EXPECT_EQ(got[i].size, expected[i].size) << "message " << i;
      EXPECT_EQ(got[i].crc, expected[i].crc) << "message " << i;
    }
    messages += got.size();
  }
  std::printf("ROS 2 bags: %d sqlite3 and %d MCAP files, %zu messages as their oracles\n", db3,
              mcap, messages);
  EXPECT_GE(db3, 20);
  EXPECT_GE(mcap, 20);
}

// topics() (sqlite3's counts, an MCAP's message indexes, or a walk) gives
// each topic's type, count and first and last log times as the oracles'
// summaries list them.
TEST(Rosbag2, TopicCountsAndTimesAreTheOraclesSummaries) {
  const auto bags = oracle_bags();
  if (bags.empty()) GTEST_SKIP() << kRos2 << " absent";
  int topics_checked = 0;
  for (const auto& [bag, oracle] : bags) {
    SCOPED_TRACE(bag.string());
    std::string summary_path = oracle.string();
    summary_path.replace(summary_path.size() - 13, 13, ".summary.json");
    std::ifstream in(summary_path);
    std::stringstream text;
    text << in.rdbuf();
    const test::Json summary = test::parse_json(text.str());
    std::map<std::string, Ros2Topic> ours;
    for (const Ros2Topic& t : Ros2BagReader(bag.string()).topics()) ours[t.name] = t;
    for (const test::Json& t : summary["topics"].array) {
      const std::string name = t["topic"].text;
      ASSERT_TRUE(ours.count(name)) << name;
      const Ros2Topic& mine = ours[name];
      EXPECT_EQ(mine.type, t["type"].text) << name;
      EXPECT_EQ(mine.message_count, std::stoull(t["count"].text)) << name;
      if (mine.message_count > 0) {
        const bool is_mcap = t.object.count("first_log_time") > 0;
        EXPECT_EQ(mine.first_time,
                  std::stoll(t[is_mcap ? "first_log_time" : "first_timestamp"].text))
            << name;
        EXPECT_EQ(mine.last_time, std::stoll(t[is_mcap ? "last_log_time" : "last_timestamp"].text))
            << name;
      }
      ours.erase(name);
      ++topics_checked;
    }
    for (const auto& [name, t] : ours)
      EXPECT_EQ(t.message_count, 0u) << name << " not in the oracle";
  }
  EXPECT_GT(topics_checked, 60);
}

// rosbags-rs wrote one synthetic content as MCAP and as sqlite3 (94 message
// types, two messages each), recorded apart: the same topics, types and
// message sizes in the same order, and the messages without a header
// (whose stamp is the recording's) byte for byte.
TEST(Rosbag2, TheSyntheticMcapAndSqlitePairHoldTheSameMessages) {
  const fs::path root = kRos2 / "rosbags-rs_synthetic/tests/test_bags";
  if (!fs::exists(root)) GTEST_SKIP() << root << " absent";
  struct Row {
    std::string topic, type;
    std::vector<std::uint8_t> bytes;
  };
  const auto read = [](const fs::path& bag) {
    std::vector<Row> rows;
    Ros2BagReader(bag.string()).messages([&](const Ros2Message& m) {
      rows.push_back(
          {m.topic->name, m.topic->type, std::vector<std::uint8_t>(m.data, m.data + m.size)});
    });
    return rows;
  };
  const auto mcap = read(root / "test_bag_mcap"), sqlite = read(root / "test_bag_sqlite3");
  ASSERT_EQ(mcap.size(), 188u);
  ASSERT_EQ(sqlite.size(), mcap.size());
  int same_bytes = 0;
  for (std::size_t i = 0; i < mcap.size(); ++i) {
    EXPECT_EQ(mcap[i].topic, sqlite[i].topic) << i;
    EXPECT_EQ(mcap[i].type, sqlite[i].type) << i;
    EXPECT_EQ(mcap[i].bytes.size(), sqlite[i].bytes.size()) << mcap[i].topic;
    same_bytes += mcap[i].bytes == sqlite[i].bytes;
  }
  std::printf("synthetic pair: %d of %zu messages byte for byte\n", same_bytes, mcap.size());
  // The other 82 carry a header or a time, the recording's (a fixed pair of
  // files: the count is exact).
  EXPECT_EQ(same_bytes, 106);
}

// A split bag read through metadata.yaml: its files in order, every message
// of each, as reading the files one by one.
TEST(Rosbag2, BagDirectoriesReadTheirFilesInOrder) {
  for (const char* storage : {"sqlite3", "mcap"}) {
    const fs::path dir = kRos2 / "rosbag2/rosbag2_py/test/resources" / storage / "wbag";
    if (!fs::exists(dir)) GTEST_SKIP() << dir << " absent";
    Ros2BagReader reader(dir.string());
    EXPECT_EQ(reader.storage(), storage);
    ASSERT_EQ(reader.files().size(), 5u);
    std::size_t from_directory = 0;
    reader.messages([&](const Ros2Message&) { ++from_directory; });
    std::size_t from_files = 0;
    for (const std::string& f : reader.files()) {
      EXPECT_NE(f.find("wbag_" + std::to_string(&f - reader.files().data())), std::string::npos);
      Ros2BagReader(f).messages([&](const Ros2Message&) { ++from_files; });
    }
    EXPECT_EQ(from_directory, from_files);
    EXPECT_EQ(from_directory, 6074u);  // metadata.yaml's message_count
    const auto topics = reader.topics();
    std::uint64_t counted = 0;
    for (const Ros2Topic& t : topics) counted += t.message_count;
    EXPECT_EQ(counted, 6074u);
  }
}

// A bag recorded in WAL mode (rosbag2's resilient preset) is read without
// -shm and -wal files made beside it (they were, and a read-only medium could
// not be read); a write-ahead log a recorder left behind is read too.
TEST(Rosbag2, WalModeBagsLeaveNoFilesBesideThemAndTheirLogIsRead) {
  const fs::path dir = test::temp_path("rosbag2_wal");
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    Ros2BagWriter bag((dir / "flight").string(), "sqlite3");
    for (int k = 0; k < 3; ++k) {
      ImuSample s;
      s.t = 1'000'000'000 + k * 5'000'000;
      bag.write_imu("/imu0", s, "imu0");
    }
    bag.close();
  }
  const fs::path db3 = dir / "flight/flight_0.db3";
  const auto count = [](const fs::path& path) {
    std::size_t n = 0;
    Ros2BagReader(path.string()).messages([&](const Ros2Message&) { ++n; });
    return n;
  };
  const auto exec = [](sqlite3* db, const char* sql) {
    char* error = nullptr;
    ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, &error), SQLITE_OK) << error;
  };
  // In WAL mode, the log checkpointed: the main file holds every message.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db3.c_str(), &db), SQLITE_OK);
  exec(db, "PRAGMA journal_mode=WAL");
  sqlite3_close(db);
  ASSERT_FALSE(fs::exists(db3.string() + "-wal"));
  EXPECT_EQ(count(db3), 3u);
  EXPECT_EQ(count(dir / "flight"), 3u);
  EXPECT_FALSE(fs::exists(db3.string() + "-wal"));
  EXPECT_FALSE(fs::exists(db3.string() + "-shm"));
  // A recorder that stopped before its checkpoint: one message only in the log.
  ASSERT_EQ(sqlite3_open(db3.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_db_config(db, SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr), SQLITE_OK);
  exec(db,
       "INSERT INTO messages(topic_id, timestamp, data) "
       "SELECT topic_id, timestamp + 1, data FROM messages ORDER BY id LIMIT 1");
  sqlite3_close(db);
  ASSERT_GT(fs::file_size(db3.string() + "-wal"), 0u);
  EXPECT_EQ(count(db3), 4u);
  // The shared WAL-mode bags, copied: the same messages, nothing beside them.
  const fs::path talker = kRos2 / "rosbag2/rosbag2_py/test/resources/sqlite3/talker/talker.db3";
  if (!fs::exists(talker)) GTEST_SKIP() << talker << " absent";
  const fs::path copy = dir / "talker.db3";
  fs::copy_file(talker, copy);
  fs::permissions(copy, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  EXPECT_EQ(count(copy), count(talker));
  EXPECT_GT(count(copy), 0u);
  EXPECT_FALSE(fs::exists(copy.string() + "-shm"));
}

TEST(Rosbag2, BadBagsAreOneLineErrors) {
  const auto expect_error = [](const std::string& path, const std::string& needle) {
    try {
      Ros2BagReader reader(path);
      reader.messages([](const Ros2Message&) {});
      ADD_FAILURE() << path << " read without error";
    } catch (const Error& e) {  // InputError, or ConfigError for metadata.yaml
      const std::string what = e.what();
      EXPECT_NE(what.find(needle), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  };
  // A .db3 that is not sqlite.
  const std::string not_sqlite = test::temp_path("not_sqlite.db3");
  std::ofstream(not_sqlite) << "this is not a database, only text long enough to be read\n";
  expect_error(not_sqlite, "not an sqlite3 database");
  // A metadata.yaml naming a file that is not there.
  const fs::path dir = test::temp_path("missing_file_bag");
  fs::create_directories(dir);
  std::ofstream(dir / "metadata.yaml")
      << "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
         "  relative_file_paths:\n    - gone_0.db3\n";
  expect_error(dir.string(), "gone_0.db3");
  expect_error((dir / "metadata.yaml").string(), "not a ROS 2 bag");
  expect_error(test::temp_path("nothing_here.mcap"), "no such file");
  // A directory without metadata.yaml.
  const fs::path empty = test::temp_path("no_metadata");
  fs::create_directories(empty);
  expect_error(empty.string(), "without metadata.yaml");
}

}  // namespace
}  // namespace fmc
