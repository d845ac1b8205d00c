// fmc-svil bag: `info --json` on every real ROS 2 bag (files and bag
// directories) gives the counts of the oracles' summaries; convert and export
// carry a simulated flight between ROS1, MCAP, sqlite3 and EuRoC unchanged;
// bad bags are a one-line error and a non-zero exit.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/support/cli_runner.hpp"
#include "tests/support/json.hpp"
#include "tests/support/read_file.hpp"

namespace fmc {
namespace {

namespace fs = std::filesystem;
using test::CliResult;
using test::Json;
using test::run_cli;

const fs::path kRos2 = fs::path(FMC_SHARED_DIR) / "data/real/ros2";

TEST(BagCli, InfoCountsEveryRealBagsTopics) {
  if (!fs::exists(kRos2)) GTEST_SKIP() << kRos2 << " absent";
  int bags = 0;
  for (const auto& e : fs::recursive_directory_iterator(kRos2)) {
    const std::string name = e.path().filename().string();
    const std::string suffix = ".summary.json";
    if (name.size() <= suffix.size() || name.substr(name.size() - suffix.size()) != suffix)
      continue;
    const std::string o = e.path().string();
    const auto cut = o.find("/_oracle/");
    const std::string bag =
        o.substr(0, cut) + "/" + o.substr(cut + 9, o.size() - cut - 9 - suffix.size());
    SCOPED_TRACE(bag);
    const CliResult r = run_cli("bag info --json '" + bag + "'");
    ASSERT_EQ(r.exit_code, 0) << r.out;
    const Json info = test::parse_json(r.out);
    std::map<std::string, std::string> counts;
    for (const Json& t : info["topics"].array) counts[t["name"].text] = t["count"].text;
    const Json oracle = test::parse_json(test::read_file(e.path()));
    std::uint64_t total = 0;
    for (const Json& t : oracle["topics"].array) {
      EXPECT_EQ(counts[t["topic"].text], t["count"].text) << t["topic"].text;
      total += std::stoull(t["count"].text);
    }
    EXPECT_EQ(info["message_count"].text, std::to_string(total));
    ++bags;
  }
  EXPECT_GE(bags, 45);
  // A split bag's directory: the counts of its five files together.
  const fs::path wbag = kRos2 / "rosbag2/rosbag2_py/test/resources/mcap/wbag";
  const CliResult r = run_cli("bag info --json " + wbag.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(test::parse_json(r.out)["message_count"].text, "6074");
  EXPECT_EQ(test::parse_json(r.out)["files"].array.size(), 5u);
}

TEST(BagCli, ConvertAndExportCarryAFlightUnchanged) {
  const std::string dir = test::fresh_temp_dir("bag_convert");
  const CliResult sim = run_cli(
      "simulate " + std::string(FMC_SOURCE_DIR) +
      "/configs/sim/demo.yaml --duration 0.5 --quiet --ros2 sqlite3 --out " + dir + "/flight");
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  // sqlite3 -> ROS1 -> MCAP -> EuRoC: the EuRoC folder the simulator wrote.
  for (const std::string& step :
       {"bag convert " + dir + "/flight/flight_ros2 " + dir + "/ros1.bag",
        "bag convert " + dir + "/ros1.bag " + dir + "/mcap --storage mcap",
        "bag export " + dir + "/mcap --out " + dir + "/euroc --quiet"}) {
    const CliResult r = run_cli(step);
    ASSERT_EQ(r.exit_code, 0) << step << "\n" << r.out;
  }
  EXPECT_EQ(test::read_file(dir + "/euroc/mav0/imu0/data.csv"),
            test::read_file(dir + "/flight/mav0/imu0/data.csv"));
  for (const char* cam : {"cam0", "cam1"}) {
    const std::string list = test::read_file(dir + "/flight/mav0/" + cam + "/data.csv");
    EXPECT_EQ(test::read_file(dir + "/euroc/mav0/" + cam + "/data.csv"), list) << cam;
    // Every image, pixel for pixel (PNG is lossless; so is each bag).
    std::stringstream lines(list);
    std::string line;
    int images = 0;
    while (std::getline(lines, line)) {
      if (line.empty() || line[0] == '#') continue;
      const std::string png = line.substr(line.find(',') + 1);
      EXPECT_EQ(test::read_file(dir + "/euroc/mav0/" + cam + "/data/" + png),
                test::read_file(dir + "/flight/mav0/" + cam + "/data/" + png))
          << png;
      ++images;
    }
    EXPECT_GE(images, 10) << cam;
  }
  // Nothing is overwritten.
  const CliResult again = run_cli("bag convert " + dir + "/ros1.bag " + dir + "/mcap");
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.out.find("not overwritten"), std::string::npos) << again.out;
}

TEST(BagCli, BadBagsAreOneLineErrors) {
  const fs::path talker = kRos2 / "rosbag2/rosbag2_py/test/resources/mcap/talker/talker.mcap";
  if (!fs::exists(talker)) GTEST_SKIP() << talker << " absent";
  const std::string dir = test::fresh_temp_dir("bag_bad");
  // Cut mid-chunk, and a file that is not sqlite.
  const std::string bytes = test::read_file(talker);
  const std::string cut = dir + "/cut.mcap";
  std::ofstream(cut, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  test::write_text_file(dir + "/text.db3", "not a database at all, just some text to read\n");
  const std::string sensors = std::string(FMC_SOURCE_DIR) + "/configs/sensors/";
  for (const std::string& args :
       {"bag info " + cut, "bag info " + dir + "/text.db3", "bag info " + dir + "/none.mcap",
        "bag export " + cut + " --out " + dir + "/export",
        "run " + std::string(FMC_SOURCE_DIR) + "/configs/pipelines/fmc_svil.yaml --data " + cut +
            " --camchain " + sensors + "d455_camchain.yaml --imu " + sensors +
            "d455_imu.yaml --out " + dir + "/run --quiet",
        std::string("bag frobnicate x")}) {
    SCOPED_TRACE(args);
    const CliResult r = run_cli(args);
    EXPECT_NE(r.exit_code, 0) << r.out;
    EXPECT_NE(r.out.find("error:"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("error:"), r.out.rfind("error:")) << r.out;  // one error line
    EXPECT_EQ(r.out.find("terminate"), std::string::npos) << r.out;
  }
}

}  // namespace
}  // namespace fmc
