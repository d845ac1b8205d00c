// libFuzzer target: the line-oriented text files we read (core/delimited_file.hpp
// underneath): trajectories (TUM, EuRoC CSV), covariance sidecars, and a EuRoC
// folder's IMU, ground-truth and image-list CSVs; the first byte picks the file.
#include <cstddef>
#include <cstdint>

#include "core/error.hpp"
#include "core/trajectory_io.hpp"
#include "frontends/euroc_dataset.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int kind = data[0] % 6;
  static const char* const kSuffix[] = {".tum", ".csv", ".cov", "_imu.csv", "_gt.csv", "_cam.csv"};
  const std::string path = fmc::fuzz::as_file(data + 1, size - 1, kSuffix[kind]);
  try {
    switch (kind) {
      case 0:
      case 1:
        (void)fmc::read_trajectory(path);
        break;
      case 2:
        (void)fmc::read_covariance_sidecar(path);
        break;
      case 3:
        (void)fmc::read_euroc_imu(path);
        break;
      case 4:
        (void)fmc::read_euroc_groundtruth(path);
        break;
      default:
        (void)fmc::read_euroc_image_list(path);
        break;
    }
  } catch (const fmc::Error&) {
  }
  return 0;
}
