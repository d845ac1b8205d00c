#include "apps/run_input.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>

#include "tests/support/error_message.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

const std::string kMicro = std::string(FMC_SHARED_DIR) + "/data/real/euroc_v101_micro";

// An EuRoC/ASL folder with its own sensor.yaml files and no Kalibr files runs
// on its own calibration, and says so; a camchain given explicitly wins.
TEST(RunInput, AnEurocFolderBringsItsOwnCalibration) {
  if (!std::filesystem::exists(kMicro + "/mav0/cam0/sensor.yaml"))
    GTEST_SKIP() << "real EuRoC folder absent (" << kMicro << ")";
  RunInputOptions options;
  options.data = kMicro;
  const RunInput own = open_run_input(options);
  EXPECT_EQ(own.kind, "euroc");
  EXPECT_NE(own.camchain_source.find("sensor.yaml"), std::string::npos) << own.camchain_source;
  EXPECT_NE(own.imu_source.find("sensor.yaml"), std::string::npos) << own.imu_source;
  ASSERT_EQ(own.cameras.cameras.size(), 2u);
  EXPECT_EQ(own.cameras.cameras[0].width, 752);
  EXPECT_DOUBLE_EQ(own.imu.update_rate_hz, 200.0);
  options.camchain = std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml";
  const RunInput given = open_run_input(options);
  EXPECT_EQ(given.camchain_source, *options.camchain);
  EXPECT_EQ(given.cameras.cameras[0].width, 848);
  EXPECT_NE(given.imu_source.find("sensor.yaml"), std::string::npos) << given.imu_source;
}

// A named pipe as the input (the readers open their file more than once, the
// first open would block for ever) is refused by name, at once.
TEST(RunInput, APipeIsRefusedWithoutBlocking) {
  const std::string fifo = test::temp_path("input.bag");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  RunInputOptions options;
  options.data = fifo;
  EXPECT_EQ(test::error_of([&] { open_run_input(options); }),
            fifo +
                ": not a file or directory (a pipe, socket or device: the input is read more "
                "than once, give a file)");
}

}  // namespace
}  // namespace fmc
