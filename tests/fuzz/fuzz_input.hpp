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

}  // namespace fmc::fuzz
