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
#include <set>
#include <string>

namespace fmc::fuzz {

// The files as_file writes, removed when the fuzzer exits.
class ScratchFiles {
 public:
  ~ScratchFiles() {
    for (const std::string& path : paths_) std::remove(path.c_str());
  }
  void add(const std::string& path) { paths_.insert(path); }

 private:
  std::set<std::string> paths_;
};

// `data` written to a file of this process that ends in `suffix` (the
// readers choose the format by the name), rewritten for each input.
inline std::string as_file(const std::uint8_t* data, std::size_t size, const std::string& suffix) {
  static ScratchFiles scratch;
  const std::string path =
      "/tmp/fmc_fuzz_" + std::to_string(static_cast<long>(::getpid())) + suffix;
  scratch.add(path);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  if (std::fclose(f) != 0) std::abort();
  return path;
}

}  // namespace fmc::fuzz
