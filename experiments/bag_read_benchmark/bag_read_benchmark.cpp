// Benchmark: reading one flight as a SensorStream (every IMU sample, every
// stereo pair decoded to mono8) from each form it can be stored in: an
// EuRoC/ASL folder (PNG), a ROS 2 bag (MCAP zstd, sqlite3) and a ROS1 bag.
// Prints MB/s of the files on disk, stereo frames/s and seconds. Asserts
// nothing; experiments/bag_read_benchmark/README.md has the figures.
//
//   build/bin/bag_read_benchmark PATH...   (EuRoC folder, .bag, rosbag2 directory, .db3, .mcap)
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "core/error.hpp"
#include "experiments/benchmark_arguments.hpp"
#include "frontends/ros2_bag_stream.hpp"
#include "frontends/ros_bag.hpp"
#include "frontends/rosbag2.hpp"

namespace {

namespace fs = std::filesystem;

std::uintmax_t bytes_on_disk(const fs::path& p) {
  if (fs::is_regular_file(p)) return fs::file_size(p);
  std::uintmax_t total = 0;
  for (const auto& e : fs::recursive_directory_iterator(p))
    if (e.is_regular_file()) total += e.file_size();
  return total;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace fmc;
  if (argc < 2 ||
      bench::help_requested(
          argc, argv,
          "usage: bag_read_benchmark PATH...\n"
          "Reads each flight (EuRoC/ASL folder, ROS1 .bag, rosbag2 directory, .db3, .mcap;\n"
          "topics /cam0/image_raw, /cam1/image_raw, /imu0) as a sensor stream, images decoded,\n"
          "and prints MB/s of its files, stereo frames/s and seconds.\n")) {
    if (argc < 2) std::fprintf(stderr, "bag_read_benchmark: give one or more flights\n");
    return argc < 2 ? 2 : 0;
  }
  const BagTopics topics{"/cam0/image_raw", "/cam1/image_raw", "/imu0"};
  std::printf("%-12s %10s %9s %10s %9s %8s  %s\n", "format", "MB", "seconds", "MB/s", "frames",
              "frames/s", "path");
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string path = argv[i];
      std::string format;
      std::unique_ptr<SensorStream> stream;
      const auto start = std::chrono::steady_clock::now();
      if (fs::path(path).extension() == ".bag") {
        format = "ros1";
        stream = open_bag_stream(path, topics);
      } else if (is_ros2_bag(path)) {
        format = Ros2BagReader(path).storage();
        stream = open_ros2_bag_stream(path, topics);
      } else {
        format = "euroc";
        stream = open_euroc_stream(path);
      }
      std::size_t frames = 0, imu = 0;
      while (const auto e = stream->next())
        (e->kind == SensorEvent::Kind::kStereo ? frames : imu)++;
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      // An EuRoC folder's data is its mav0/ (a simulator's folder holds bags beside it).
      const double mb = static_cast<double>(bytes_on_disk(
                            format == "euroc" ? fs::path(path) / "mav0" : fs::path(path))) /
                        1e6;
      std::printf("%-12s %10.1f %9.2f %10.1f %9zu %8.1f  %s\n", format.c_str(), mb, seconds,
                  mb / seconds, frames, frames / seconds, path.c_str());
      std::fflush(stdout);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bag_read_benchmark: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
