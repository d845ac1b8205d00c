// Helpers for the libFuzzer targets: the input as a file for the readers that
// take a path, and the rule every target checks (a reader of outside data
// either returns or throws fmc::Error; anything else, a crash or a sanitizer
// report, is a bug).
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>

#include "core/error.hpp"
#include "frontends/bag_stream.hpp"

namespace fmc::fuzz {

// The files and folders the helpers write, removed when the fuzzer exits.
class ScratchFiles {
 public:
  ~ScratchFiles() {
    for (const std::string& path : paths_) std::filesystem::remove_all(path);
  }
  void add(const std::string& path) { paths_.insert(path); }

 private:
  std::set<std::string> paths_;
};

inline ScratchFiles& scratch_files() {
  static ScratchFiles scratch;
  return scratch;
}

inline void write_or_abort(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  if (std::fclose(f) != 0) std::abort();
}

// `data` written to a file of this process that ends in `suffix` (the
// readers choose the format by the name), rewritten for each input.
inline std::string as_file(const std::uint8_t* data, std::size_t size, const std::string& suffix) {
  const std::string path =
      "/tmp/fmc_fuzz_" + std::to_string(static_cast<long>(::getpid())) + suffix;
  scratch_files().add(path);
  write_or_abort(path, data, size);
  return path;
}

// An EuRoC/ASL folder of this process whose mav0/cam0, cam1 and imu0
// sensor.yaml are `parts` (missing parts: no file), rewritten for each input.
inline std::string as_euroc_folder(const std::string* parts, std::size_t count) {
  const std::string root =
      "/tmp/fmc_fuzz_" + std::to_string(static_cast<long>(::getpid())) + "_euroc";
  scratch_files().add(root);
  const char* sensors[3] = {"cam0", "cam1", "imu0"};
  for (std::size_t i = 0; i < 3; ++i) {
    const std::string dir = root + "/mav0/" + sensors[i];
    std::filesystem::create_directories(dir);
    std::filesystem::remove(dir + "/sensor.yaml");
    if (i < count)
      write_or_abort(dir + "/sensor.yaml", reinterpret_cast<const std::uint8_t*>(parts[i].data()),
                     parts[i].size());
  }
  return root;
}

// Runs `read`: fmc::Error is a reader's answer to bad input; anything else
// (another exception, a crash, a sanitizer report) escapes to the fuzzer.
template <typename Read>
void allow_input_errors(Read read) {
  try {
    read();
  } catch (const fmc::Error&) {
  }
}

// A bag's topics as a run takes them: its first two image topics (one
// serves as both when alone) and its first IMU topic.
struct StreamTopics {
  BagTopics topics;
  void add(const std::string& name, bool image, bool imu) {
    if (imu && topics.imu.empty()) topics.imu = name;
    if (image) (topics.cam0.empty() ? topics.cam0 : topics.cam1) = name;
  }
  // The bag read as a sensor stream (`open(topics)`) to its end, when it has
  // the topics.
  template <typename Open>
  void read_stream(Open open) {
    if (topics.cam1.empty()) topics.cam1 = topics.cam0;
    if (topics.cam0.empty() || topics.imu.empty()) return;
    allow_input_errors([&] {
      const auto stream = open(topics);
      while (stream->next()) {
      }
    });
  }
};

}  // namespace fmc::fuzz
