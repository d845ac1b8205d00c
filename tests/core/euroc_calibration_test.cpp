#include "core/euroc_calibration.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "core/so3.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

const std::string kMicro = std::string(FMC_SHARED_DIR) + "/data/real/euroc_v101_micro";

// EuRoC's own files for V1_01 (the VI-Sensor): the figures are theirs, read
// back exactly; the stereo extrinsic is the chained T_BS of the two cameras
// (a 0.110 m baseline along x, 0.82 deg of rotation).
TEST(EurocCalibration, ReadsTheRealV101SensorFiles) {
  if (!std::filesystem::exists(kMicro + "/mav0/cam0/sensor.yaml"))
    GTEST_SKIP() << "real EuRoC folder absent (" << kMicro << ")";
  const std::optional<EurocCalibration> c = read_euroc_calibration(kMicro);
  ASSERT_TRUE(c.has_value());
  ASSERT_EQ(c->cameras.cameras.size(), 2u);
  const CameraCalibration& cam0 = c->cameras.cameras[0];
  const CameraCalibration& cam1 = c->cameras.cameras[1];
  EXPECT_EQ(cam0.name, "cam0");
  EXPECT_EQ(cam0.width, 752);
  EXPECT_EQ(cam0.height, 480);
  EXPECT_EQ(cam0.distortion, DistortionModel::kRadtan);
  EXPECT_DOUBLE_EQ(cam0.intrinsics[0], 458.654);
  EXPECT_DOUBLE_EQ(cam0.intrinsics[3], 248.375);
  EXPECT_DOUBLE_EQ(cam0.distortion_coeffs[0], -0.28340811);
  // The IMU is the body (its T_BS is the identity): T_cam_imu is T_BS^-1.
  Eigen::Matrix4d T_BS;
  T_BS << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975, 0.999557249008,
      0.0149672133247, 0.025715529948, -0.064676986768, -0.0257744366974, 0.00375618835797,
      0.999660727178, 0.00981073058949, 0, 0, 0, 1;
  const Pose T_cam0_imu_expected = Pose::from_matrix(T_BS).inverse();
  EXPECT_LT((cam0.T_cam_imu.p - T_cam0_imu_expected.p).norm(), 1e-9);
  EXPECT_LT(log_so3(cam0.T_cam_imu.q.conjugate() * T_cam0_imu_expected.q).norm(), 1e-6);
  ASSERT_TRUE(cam1.has_T_cn_cnm1);
  // cam1 from cam0 as the two T_BS chain: [-0.11007, 0.00040, -0.00085] m, 0.818 deg.
  EXPECT_NEAR(cam1.T_cn_cnm1.p.x(), -0.11007, 1e-5);
  EXPECT_NEAR(cam1.T_cn_cnm1.p.y(), 0.00040, 1e-5);
  EXPECT_NEAR(log_so3(cam1.T_cn_cnm1.q).norm() * 180.0 / M_PI, 0.818, 1e-3);
  EXPECT_DOUBLE_EQ(c->imu.gyroscope_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(c->imu.accelerometer_random_walk, 3.0e-3);
  EXPECT_DOUBLE_EQ(c->imu.update_rate_hz, 200.0);
  EXPECT_NE(c->source.find("sensor.yaml"), std::string::npos);
}

TEST(EurocCalibration, AFolderWithoutSensorFilesHasNone) {
  const std::string dir = test::temp_path("euroc_none");
  std::filesystem::create_directories(dir + "/mav0/cam0");
  EXPECT_FALSE(read_euroc_calibration(dir).has_value());
}

// A malformed file fails with its path and the field, not a crash.
TEST(EurocCalibration, ABadFieldNamesTheFile) {
  if (!std::filesystem::exists(kMicro + "/mav0/cam0/sensor.yaml"))
    GTEST_SKIP() << "real EuRoC folder absent (" << kMicro << ")";
  const std::string dir = test::temp_path("euroc_bad");
  for (const char* sensor : {"cam0", "cam1", "imu0"}) {
    std::filesystem::create_directories(dir + "/mav0/" + sensor);
    std::filesystem::copy_file(kMicro + "/mav0/" + sensor + "/sensor.yaml",
                               dir + "/mav0/" + sensor + "/sensor.yaml");
  }
  {
    const std::string path = dir + "/mav0/cam1/sensor.yaml";
    std::ifstream in(path);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto at = text.find("radial-tangential");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 17, "fisheye-42");
    std::ofstream(path) << text;
  }
  std::string message = test::error_of([&] { read_euroc_calibration(dir); });
  EXPECT_NE(message.find("cam1/sensor.yaml"), std::string::npos) << message;
  EXPECT_NE(message.find("distortion_model"), std::string::npos) << message;
  std::filesystem::remove(dir + "/mav0/imu0/sensor.yaml");
  message = test::error_of([&] { read_euroc_calibration(dir); });
  EXPECT_NE(message.find("imu0/sensor.yaml"), std::string::npos) << message;
}

}  // namespace
}  // namespace fmc
