#include "core/euroc_calibration.hpp"

#include <fstream>
#include <sstream>

#include "core/error.hpp"
#include "core/trajectory_io.hpp"

namespace fmc {
namespace {

// The files start with OpenCV's "%YAML:1.0", which is no YAML directive.
ConfigNode load_sensor_yaml(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open");
  std::ostringstream text;
  std::string line;
  while (std::getline(in, line)) text << (line.rfind("%YAML", 0) == 0 ? "" : line) << '\n';
  return ConfigNode::parse(text.str(), path);
}

// T_BS as EuRoC writes it: {cols: 4, rows: 4, data: [16 numbers, row-major]}.
Pose read_T_BS(const ConfigNode& sensor) {
  const ConfigNode node = sensor["T_BS"];
  if (node.get<int>("rows") != 4 || node.get<int>("cols") != 4) node.fail("expected a 4x4 matrix");
  const std::vector<double> v = node["data"].as_numbers(16);
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = v[static_cast<std::size_t>(4 * r + c)];
  return rigid_transform(T, node["data"]);
}

CameraCalibration read_camera(const std::string& path, const std::string& name,
                              const Pose& T_body_imu) {
  const ConfigNode n = load_sensor_yaml(path);
  CameraCalibration cam;
  cam.name = name;
  cam.camera_model = n.get<std::string>("camera_model");
  if (cam.camera_model != "pinhole")
    n["camera_model"].fail("unsupported camera model '" + cam.camera_model +
                           "' (supported: pinhole)");
  const auto k = n["intrinsics"].as_numbers(4);
  cam.intrinsics = Eigen::Vector4d(k[0], k[1], k[2], k[3]);
  if (cam.intrinsics[0] <= 0.0 || cam.intrinsics[1] <= 0.0)
    n["intrinsics"].fail("focal lengths fu, fv must be positive");
  const std::string model = n.get<std::string>("distortion_model");
  if (model == "radial-tangential" || model == "radtan") {
    cam.distortion = DistortionModel::kRadtan;
  } else if (model == "equidistant") {
    cam.distortion = DistortionModel::kEquidistant;
  } else {
    n["distortion_model"].fail("unknown distortion model '" + model +
                               "' (valid: radial-tangential, equidistant)");
  }
  const auto d = n["distortion_coefficients"].as_numbers(4);
  cam.distortion_coeffs = Eigen::Vector4d(d[0], d[1], d[2], d[3]);
  const auto resolution = n["resolution"].as_numbers(2);
  cam.width = static_cast<int>(resolution[0]);
  cam.height = static_cast<int>(resolution[1]);
  if (cam.width <= 0 || cam.height <= 0) n["resolution"].fail("width and height must be positive");
  // p_cam = T_BS_cam^-1 p_body = T_BS_cam^-1 T_BS_imu p_imu.
  cam.T_cam_imu = read_T_BS(n).inverse() * T_body_imu;
  cam.rostopic = "/" + name + "/image_raw";
  return cam;
}

}  // namespace

std::optional<EurocCalibration> read_euroc_calibration(const std::string& dir) {
  const std::string mav0 = dir + "/mav0";
  if (!file_exists(mav0 + "/cam0/sensor.yaml")) return std::nullopt;
  EurocCalibration out;
  const std::string imu_path = mav0 + "/imu0/sensor.yaml";
  if (!file_exists(imu_path)) throw InputError(imu_path + ": missing (beside cam0/sensor.yaml)");
  const ConfigNode imu = load_sensor_yaml(imu_path);
  const Pose T_body_imu = read_T_BS(imu);
  out.imu.accelerometer_noise_density = imu.get<double>("accelerometer_noise_density");
  out.imu.accelerometer_random_walk = imu.get<double>("accelerometer_random_walk");
  out.imu.gyroscope_noise_density = imu.get<double>("gyroscope_noise_density");
  out.imu.gyroscope_random_walk = imu.get<double>("gyroscope_random_walk");
  out.imu.update_rate_hz = imu.get<double>("rate_hz");
  for (const char* key : {"accelerometer_noise_density", "accelerometer_random_walk",
                          "gyroscope_noise_density", "gyroscope_random_walk", "rate_hz"})
    if (!(imu.get<double>(key) > 0.0)) imu[key].fail("expected a positive number");
  out.imu.rostopic = "/imu0";
  for (const char* name : {"cam0", "cam1"}) {
    const std::string path = mav0 + "/" + name + "/sensor.yaml";
    if (!file_exists(path)) throw InputError(path + ": missing (beside cam0/sensor.yaml)");
    out.cameras.cameras.push_back(read_camera(path, name, T_body_imu));
  }
  CameraCalibration& cam1 = out.cameras.cameras[1];
  cam1.has_T_cn_cnm1 = true;
  cam1.T_cn_cnm1 = cam1.T_cam_imu * out.cameras.cameras[0].T_cam_imu.inverse();
  out.source = mav0 + "/{cam0,cam1,imu0}/sensor.yaml";
  return out;
}

}  // namespace fmc
