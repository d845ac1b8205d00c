// libFuzzer target: trajectory files (core/trajectory_io.hpp: TUM, EuRoC CSV)
// and covariance sidecars; the first byte picks the format.
#include <cstddef>
#include <cstdint>

#include "core/error.hpp"
#include "core/trajectory_io.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int format = data[0] % 3;
  const char* suffix = format == 0 ? ".tum" : format == 1 ? ".csv" : ".cov";
  const std::string path = fmc::fuzz::as_file(data + 1, size - 1, suffix);
  try {
    if (format == 2)
      (void)fmc::read_covariance_sidecar(path);
    else
      (void)fmc::read_trajectory(path);
  } catch (const fmc::Error&) {
  }
  return 0;
}
