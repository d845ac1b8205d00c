// libFuzzer target: YAML configuration read through ConfigNode
// (core/config.hpp): Kalibr camchain and IMU files, tag maps, --set
// overrides, an EuRoC/ASL folder's sensor.yaml files (cam0, cam1, imu0,
// separated by NUL bytes) and fault plans (run --faults); the first byte
// picks the reader.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/calibration.hpp"
#include "core/config.hpp"
#include "core/error.hpp"
#include "core/euroc_calibration.hpp"
#include "core/tag_map.hpp"
#include "sim/fault_injection.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    switch (data[0] % 6) {
      case 0:
        (void)fmc::read_camchain(fmc::ConfigNode::parse(text, "camchain.yaml"));
        break;
      case 1:
        (void)fmc::read_imu_calibration(fmc::ConfigNode::parse(text, "imu.yaml"));
        break;
      case 2:
        (void)fmc::read_tag_map(fmc::ConfigNode::parse(text, "tag_map.yaml"));
        break;
      case 4: {
        std::string parts[3];
        std::size_t count = 0, from = 0;
        while (count < 3) {
          const std::size_t nul = text.find('\0', from);
          parts[count++] = text.substr(from, nul == std::string::npos ? nul : nul - from);
          if (nul == std::string::npos) break;
          from = nul + 1;
        }
        (void)fmc::read_euroc_calibration(fmc::fuzz::as_euroc_folder(parts, count));
        break;
      }
      case 5:
        (void)fmc::read_fault_plan_file(fmc::fuzz::as_file(
            reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), ".yaml"));
        break;
      default: {
        // An override KEY=VALUE (the text up to the first newline) applied to
        // the rest as a document.
        const auto newline = text.find('\n');
        if (newline == std::string::npos) return 0;
        const fmc::ConfigOverride override = fmc::ConfigOverride::parse(text.substr(0, newline));
        const std::string rest = text.substr(newline + 1);
        (void)fmc::ConfigNode::load_file(
            fmc::fuzz::as_file(reinterpret_cast<const std::uint8_t*>(rest.data()), rest.size(),
                               ".yaml"),
            {override});
        break;
      }
    }
  } catch (const fmc::Error&) {
  }
  return 0;
}
