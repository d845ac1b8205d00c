// fmc-svil bag: what a ROS1 or ROS 2 bag holds, its stereo + IMU flight as an
// EuRoC/ASL folder, and conversion between ROS1, MCAP and sqlite3.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "apps/progress.hpp"
#include "core/error.hpp"
#include "core/euroc_layout.hpp"
#include "core/json_string.hpp"
#include "frontends/ros2_bag_stream.hpp"
#include "frontends/ros_bag.hpp"
#include "frontends/rosbag2.hpp"
#include "frontends/rosbag2_writer.hpp"
#include "sim/euroc_writer.hpp"

namespace fmc {
namespace {

namespace fs = std::filesystem;

bool is_ros1_bag(const std::string& path) {
  return fs::path(path).extension() == ".bag" && fs::is_regular_file(path);
}

struct BagSummary {
  std::string format, storage;
  std::vector<std::string> files;
  std::vector<BagTopicSummary> topics;
  std::uint64_t messages = 0;
  TimeNs start = 0, end = 0;
};

BagSummary summarize(const std::string& path) {
  BagSummary s;
  if (is_ros1_bag(path)) {
    s.format = "ros1";
    s.storage = "rosbag";
    s.files = {path};
    s.topics = summarize_bag_topics(path);
  } else if (is_ros2_bag(path)) {
    Ros2BagReader reader(path);
    s.format = "ros2";
    s.storage = reader.storage();
    s.files = reader.files();
    for (const Ros2Topic& t : reader.topics())
      s.topics.push_back({t.name, t.type, t.message_count, t.first_time, t.last_time});
  } else {
    throw InputError(path + (fs::exists(path) ? ": not a bag (a ROS1 .bag, a rosbag2 directory, "
                                                ".db3 or .mcap)"
                                              : ": no such file or directory"));
  }
  std::sort(s.topics.begin(), s.topics.end(),
            [](const BagTopicSummary& a, const BagTopicSummary& b) { return a.name < b.name; });
  bool any = false;
  for (const BagTopicSummary& t : s.topics) {
    if (t.count == 0) continue;
    s.start = any ? std::min(s.start, t.first) : t.first;
    s.end = any ? std::max(s.end, t.last) : t.last;
    any = true;
    s.messages += t.count;
  }
  return s;
}

double frequency_hz(const BagTopicSummary& t) {
  return t.count > 1 && t.last > t.first ? (t.count - 1) / ns_to_seconds(t.last - t.first) : 0.0;
}

int bag_info(int argc, const char* const* argv) {
  ArgParser args("bag info PATH",
                 "What a bag holds: format and storage, files, start, end and duration, and per "
                 "topic its type, message count and mean frequency.");
  args.positional("PATH", "ROS1 .bag, rosbag2 directory, .db3 or .mcap");
  args.flag("json", "print JSON instead of text");
  if (!args.parse(argc, argv)) return 0;
  const std::string path = args.get("PATH");
  const BagSummary s = summarize(path);
  const double duration = ns_to_seconds(s.end - s.start);
  if (args.flag_set("json")) {
    std::printf("{\"path\": %s, \"format\": \"%s\", \"storage\": \"%s\", \"files\": [",
                json_string(path).c_str(), s.format.c_str(), s.storage.c_str());
    for (std::size_t i = 0; i < s.files.size(); ++i)
      std::printf("%s%s", i ? ", " : "", json_string(s.files[i]).c_str());
    std::printf(
        "], \"start_ns\": %lld, \"end_ns\": %lld, \"duration_s\": %.9f, \"message_count\": %llu, "
        "\"topics\": [",
        static_cast<long long>(s.start), static_cast<long long>(s.end), duration,
        static_cast<unsigned long long>(s.messages));
    for (std::size_t i = 0; i < s.topics.size(); ++i) {
      const BagTopicSummary& t = s.topics[i];
      std::printf(
          "%s{\"name\": %s, \"type\": %s, \"count\": %llu, \"frequency_hz\": %.6f, \"first_ns\": "
          "%lld, \"last_ns\": %lld}",
          i ? ", " : "", json_string(t.name).c_str(), json_string(t.type).c_str(),
          static_cast<unsigned long long>(t.count), frequency_hz(t),
          static_cast<long long>(t.first), static_cast<long long>(t.last));
    }
    std::printf("]}\n");
    return 0;
  }
  std::printf("path:      %s\nformat:    %s (%s), %zu file%s\n", path.c_str(),
              s.format == "ros1" ? "ROS1 bag" : "ROS 2 bag", s.storage.c_str(), s.files.size(),
              s.files.size() == 1 ? "" : "s");
  std::printf("start:     %s s\nend:       %s s\nduration:  %.3f s\nmessages:  %llu\ntopics:\n",
              format_seconds(s.start).c_str(), format_seconds(s.end).c_str(), duration,
              static_cast<unsigned long long>(s.messages));
  std::size_t name_width = 5, type_width = 4;
  for (const BagTopicSummary& t : s.topics) {
    name_width = std::max(name_width, t.name.size());
    type_width = std::max(type_width, t.type.size());
  }
  for (const BagTopicSummary& t : s.topics)
    std::printf("  %-*s  %-*s  %8llu msgs  %9.3f Hz\n", static_cast<int>(name_width),
                t.name.c_str(), static_cast<int>(type_width), t.type.c_str(),
                static_cast<unsigned long long>(t.count), frequency_hz(t));
  return 0;
}

int bag_export(int argc, const char* const* argv) {
  ArgParser args("bag export PATH --out DIR --cam0 TOPIC --cam1 TOPIC --imu TOPIC",
                 "Writes a bag's stereo + IMU flight as an EuRoC/ASL folder: DIR/mav0/cam0 and "
                 "cam1 (PNG, mono8,\nthe pairs of equal header stamps), DIR/mav0/imu0/data.csv.");
  args.positional("PATH", "ROS1 .bag, rosbag2 directory, .db3 or .mcap");
  args.option("out", "DIR", "output folder (created; must not hold a dataset)", std::nullopt, true);
  args.option("cam0", "TOPIC", "left camera topic", std::string("/cam0/image_raw"));
  args.option("cam1", "TOPIC", "right camera topic", std::string("/cam1/image_raw"));
  args.option("imu", "TOPIC", "IMU topic", std::string("/imu0"));
  args.flag("quiet", "no progress output");
  if (!args.parse(argc, argv)) return 0;
  const std::string path = args.get("PATH"), out = args.get("out");
  const BagTopics topics{args.get("cam0"), args.get("cam1"), args.get("imu")};
  std::unique_ptr<SensorStream> stream;
  if (is_ros1_bag(path)) {
    stream = open_bag_stream(path, topics);
  } else if (is_ros2_bag(path)) {
    stream = open_ros2_bag_stream(path, topics);
  } else {
    throw InputError(path + ": not a bag (a ROS1 .bag, a rosbag2 directory, .db3 or .mcap)");
  }
  const EurocLayout layout(out);
  if (fs::exists(fs::path(out) / "mav0"))
    throw Error(out + ": holds a dataset already (mav0/); not overwritten");
  for (int i = 0; i < 2; ++i) fs::create_directories(layout.camera_dir(i) + "/data");
  fs::create_directories(fs::path(layout.imu_csv()).parent_path());
  std::vector<ImuSample> imu;
  std::vector<ImageEntry> entries[2];
  const ProgressLine progress("export", "frame", args.flag_set("quiet"));
  const std::size_t frames = stream->stereo_frames();
  while (const auto e = stream->next()) {
    if (e->kind == SensorEvent::Kind::kImu) {
      imu.push_back(e->imu);
      continue;
    }
    const std::string name = std::to_string(e->stereo.t) + ".png";
    int i = 0;
    for (const cv::Mat* image : {&e->stereo.left, &e->stereo.right}) {
      const std::string file = layout.camera_dir(i) + "/data/" + name;
      if (!cv::imwrite(file, *image)) throw Error(file + ": cannot write image");
      entries[i++].push_back({e->stereo.t, name});
    }
    if (entries[0].size() % 10 == 0) progress.update(entries[0].size(), frames);
  }
  write_euroc_imu(layout.imu_csv(), imu);
  for (int i = 0; i < 2; ++i) write_euroc_image_list(layout.camera_csv(i), entries[i]);
  std::printf("wrote %s (EuRoC/ASL): %zu stereo frames, %zu IMU samples\n", out.c_str(),
              entries[0].size(), imu.size());
  return 0;
}

int bag_convert(int argc, const char* const* argv) {
  ArgParser args(
      "bag convert IN OUT",
      "Converts a bag between ROS1 (.bag) and ROS 2 (a rosbag2 directory: MCAP or sqlite3).\n"
      "ROS 2 to ROS 2 copies every message as it is; to or from ROS1 the flight's messages\n"
      "are carried (sensor_msgs Image as mono8, CompressedImage decoded to mono8, Imu,\n"
      "geometry_msgs PoseStamped, at their header stamps) and other types are counted and\n"
      "left out.");
  args.positional("IN", "ROS1 .bag, rosbag2 directory, .db3 or .mcap");
  args.positional("OUT", "a .bag (ROS1) or a rosbag2 directory (created)");
  args.option("storage", "S", "ROS 2 output storage: mcap or sqlite3", std::string("mcap"));
  if (!args.parse(argc, argv)) return 0;
  const std::string in = args.get("IN"), out = args.get("OUT");
  const bool from_ros1 = is_ros1_bag(in);
  if (!from_ros1 && !is_ros2_bag(in))
    throw InputError(in + ": not a bag (a ROS1 .bag, a rosbag2 directory, .db3 or .mcap)");
  const bool to_ros1 = fs::path(out).extension() == ".bag";
  if (fs::exists(out)) throw Error(out + ": exists; not overwritten");
  std::string storage = args.get("storage");
  if (storage == "db3") storage = "sqlite3";
  SkippedMessages skipped;
  std::uint64_t copied = 0;
  if (to_ros1) {
    RosBagWriter writer(out);
    skipped = from_ros1 ? copy_bag_sensor_messages(in, writer)
                        : copy_ros2_bag_sensor_messages(in, writer);
    writer.close();
  } else {
    Ros2BagWriter writer(out, storage);
    if (from_ros1) {
      skipped = copy_bag_sensor_messages(in, writer);
    } else {
      copied = copy_ros2_bag(in, writer);
    }
    writer.close();
  }
  std::printf("wrote %s (%s)", out.c_str(), to_ros1 ? "ROS1 bag" : ("ROS 2, " + storage).c_str());
  if (copied > 0) std::printf(": %llu messages copied", static_cast<unsigned long long>(copied));
  std::printf("\n");
  for (const auto& [type, n] : skipped)
    std::printf("left out %llu messages of %s (no conversion for this type)\n",
                static_cast<unsigned long long>(n), type.c_str());
  return 0;
}

}  // namespace

int run_bag(int argc, const char* const* argv) {
  const std::string usage =
      "usage: fmc-svil bag <info|export|convert> ... [--help]\n"
      "  info PATH [--json]                        what a ROS1 or ROS 2 bag holds\n"
      "  export PATH --out DIR [--cam0 T --cam1 T --imu T]   stereo + IMU to EuRoC/ASL\n"
      "  convert IN OUT [--storage mcap|sqlite3]   between ROS1, MCAP and sqlite3\n";
  if (argc < 1 || std::string(argv[0]) == "--help" || std::string(argv[0]) == "-h") {
    std::printf("%s", usage.c_str());
    return argc < 1 ? 2 : 0;
  }
  const std::string action = argv[0];
  if (action == "info") return bag_info(argc - 1, argv + 1);
  if (action == "export") return bag_export(argc - 1, argv + 1);
  if (action == "convert") return bag_convert(argc - 1, argv + 1);
  throw UsageError("unknown bag action '" + action + "' (info, export or convert)");
}

}  // namespace fmc
