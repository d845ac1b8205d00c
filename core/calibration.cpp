#include "core/calibration.hpp"

#include <algorithm>
#include <cmath>

#include "core/output_file.hpp"

namespace fmc {

const char* to_string(DistortionModel model) {
  switch (model) {
    case DistortionModel::kNone:
      return "none";
    case DistortionModel::kRadtan:
      return "radtan";
    case DistortionModel::kEquidistant:
      return "equidistant";
  }
  return "?";
}

Pose read_transform(const ConfigNode& node) { return rigid_transform(node.as_matrix(4, 4), node); }

Pose rigid_transform(const Eigen::Matrix4d& T, const ConfigNode& node) {
  const Eigen::Matrix3d R = T.block<3, 3>(0, 0);
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4 ||
      R.determinant() < 0.0) {
    node.fail("expected a rigid transform: the 3x3 rotation block is not orthonormal");
  }
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
    node.fail("expected a rigid transform: last row must be [0, 0, 0, 1]");
  }
  return Pose::from_matrix(T);
}

CameraChain read_camchain(const ConfigNode& root) {
  root.expect_map();
  CameraChain chain;
  for (int index = 0;; ++index) {
    const std::string name = "cam" + std::to_string(index);
    const auto node = root.find(name);
    if (!node) break;
    node->expect_keys({"camera_model", "intrinsics", "distortion_model", "distortion_coeffs",
                       "T_cam_imu", "T_cn_cnm1", "resolution", "timeshift_cam_imu", "rostopic",
                       "cam_overlaps"});
    CameraCalibration cam;
    cam.name = name;
    cam.camera_model = node->get<std::string>("camera_model");
    if (cam.camera_model != "pinhole") {
      (*node)["camera_model"].fail("unsupported camera model '" + cam.camera_model +
                                   "' (supported: pinhole)");
    }
    const auto k = (*node)["intrinsics"].as_numbers(4);
    cam.intrinsics = Eigen::Vector4d(k[0], k[1], k[2], k[3]);
    if (cam.intrinsics[0] <= 0.0 || cam.intrinsics[1] <= 0.0) {
      (*node)["intrinsics"].fail("focal lengths fx, fy must be positive");
    }
    const std::string model = node->get<std::string>("distortion_model");
    if (model == "radtan") {
      cam.distortion = DistortionModel::kRadtan;
    } else if (model == "equidistant") {
      cam.distortion = DistortionModel::kEquidistant;
    } else if (model == "none") {
      cam.distortion = DistortionModel::kNone;
    } else {
      (*node)["distortion_model"].fail("unknown distortion model '" + model +
                                       "' (valid: radtan, equidistant, none)");
    }
    if (cam.distortion != DistortionModel::kNone) {
      const auto d = (*node)["distortion_coeffs"].as_numbers(4);
      cam.distortion_coeffs = Eigen::Vector4d(d[0], d[1], d[2], d[3]);
      // Real lenses stay far inside this (|k1| < 2 for radtan, |k| < 1
      // equidistant): beyond it the model folds over inside the image.
      if (cam.distortion_coeffs.cwiseAbs().maxCoeff() > 10.0)
        (*node)["distortion_coeffs"].fail(
            "a coefficient beyond +-10: check the distortion model and the values");
    }
    const auto resolution = (*node)["resolution"].as_numbers(2);
    cam.width = static_cast<int>(resolution[0]);
    cam.height = static_cast<int>(resolution[1]);
    if (cam.width <= 0 || cam.height <= 0)
      (*node)["resolution"].fail("width and height must be positive");
    cam.timeshift_cam_imu_s = node->get_or<double>("timeshift_cam_imu", 0.0);
    if (!(std::abs(cam.timeshift_cam_imu_s) <= 1.0))
      (*node)["timeshift_cam_imu"].fail(
          "must be within +-1 s (seconds, Kalibr's t_imu = t_cam + shift)");
    cam.rostopic = node->get_or<std::string>("rostopic", "");
    if (const auto t = node->find("T_cn_cnm1")) {
      cam.has_T_cn_cnm1 = true;
      cam.T_cn_cnm1 = read_transform(*t);
    }
    if (const auto t = node->find("T_cam_imu")) {
      cam.T_cam_imu = read_transform(*t);
    } else if (cam.has_T_cn_cnm1 && index > 0) {
      cam.T_cam_imu = cam.T_cn_cnm1 * chain.cameras.back().T_cam_imu;
    } else {
      node->fail("missing required key 'T_cam_imu' (or 'T_cn_cnm1' for cam1 and later)");
    }
    if (index > 0 && (cam.T_cam_imu * chain.cameras.front().T_cam_imu.inverse()).p.norm() < 1e-3)
      node->fail("sits within 1 mm of cam0: a stereo pair needs a baseline (T_cam_imu, T_cn_cnm1)");
    chain.cameras.push_back(cam);
  }
  if (chain.cameras.empty()) root.fail("no cameras: expected keys cam0, cam1, ...");
  return chain;
}

CameraChain read_camchain_file(const std::string& path) {
  return read_camchain(ConfigNode::load_file(path));
}

ImuCalibration read_imu_calibration(const ConfigNode& root) {
  const ConfigNode node = root.has("imu0") ? root["imu0"] : root;
  node.expect_keys({"accelerometer_noise_density", "accelerometer_random_walk",
                    "gyroscope_noise_density", "gyroscope_random_walk", "update_rate", "rostopic",
                    "time_offset", "T_i_b", "model"});
  ImuCalibration imu;
  imu.accelerometer_noise_density = node.get<double>("accelerometer_noise_density");
  imu.accelerometer_random_walk = node.get<double>("accelerometer_random_walk");
  imu.gyroscope_noise_density = node.get<double>("gyroscope_noise_density");
  imu.gyroscope_random_walk = node.get<double>("gyroscope_random_walk");
  imu.update_rate_hz = node.get<double>("update_rate");
  imu.rostopic = node.get_or<std::string>("rostopic", "");
  imu.time_offset_s = node.get_or<double>("time_offset", 0.0);
  // The camera-IMU offset is the camchain's timeshift_cam_imu (Kalibr's); a
  // second one here would be ignored without a word.
  if (imu.time_offset_s != 0.0)
    node["time_offset"].fail(
        "a non-zero IMU time offset is not applied: give the camera-IMU offset as the "
        "camchain's timeshift_cam_imu");
  for (const char* key : {"accelerometer_noise_density", "accelerometer_random_walk",
                          "gyroscope_noise_density", "gyroscope_random_walk", "update_rate"}) {
    if (node.get<double>(key) <= 0.0) node[key].fail("expected a positive number");
  }
  return imu;
}

ImuCalibration read_imu_calibration_file(const std::string& path) {
  return read_imu_calibration(ConfigNode::load_file(path));
}

}  // namespace fmc

#include <cstdio>
#include <memory>

namespace fmc {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

std::unique_ptr<std::FILE, FileCloser> open_yaml(const std::string& path) {
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "w"));
  if (!f) throw ConfigError(path + ": cannot open for writing");
  return f;
}

void write_matrix(std::FILE* f, const char* key, const Pose& T) {
  const Eigen::Matrix4d m = T.matrix();
  std::fprintf(f, "  %s:\n", key);
  for (int r = 0; r < 4; ++r) {
    std::fprintf(f, "    - [%.17g, %.17g, %.17g, %.17g]\n", m(r, 0), m(r, 1), m(r, 2), m(r, 3));
  }
}

}  // namespace

void write_camchain_file(const std::string& path, const CameraChain& chain) {
  auto f = open_yaml(path);
  for (std::size_t i = 0; i < chain.cameras.size(); ++i) {
    const CameraCalibration& c = chain.cameras[i];
    std::fprintf(f.get(), "cam%zu:\n  camera_model: %s\n", i, c.camera_model.c_str());
    std::fprintf(f.get(), "  intrinsics: [%.17g, %.17g, %.17g, %.17g]\n", c.intrinsics[0],
                 c.intrinsics[1], c.intrinsics[2], c.intrinsics[3]);
    std::fprintf(f.get(), "  distortion_model: %s\n", to_string(c.distortion));
    std::fprintf(f.get(), "  distortion_coeffs: [%.17g, %.17g, %.17g, %.17g]\n",
                 c.distortion_coeffs[0], c.distortion_coeffs[1], c.distortion_coeffs[2],
                 c.distortion_coeffs[3]);
    std::fprintf(f.get(), "  resolution: [%d, %d]\n  timeshift_cam_imu: %.17g\n", c.width, c.height,
                 c.timeshift_cam_imu_s);
    if (!c.rostopic.empty()) std::fprintf(f.get(), "  rostopic: %s\n", c.rostopic.c_str());
    write_matrix(f.get(), "T_cam_imu", c.T_cam_imu);
    if (i > 0)
      write_matrix(f.get(), "T_cn_cnm1", c.T_cam_imu * chain.cameras[i - 1].T_cam_imu.inverse());
  }
  check_output(f.get(), path);
}

void write_imu_calibration_file(const std::string& path, const ImuCalibration& imu) {
  auto f = open_yaml(path);
  std::fprintf(
      f.get(),
      "imu0:\n  accelerometer_noise_density: %.17g\n  accelerometer_random_walk: %.17g\n"
      "  gyroscope_noise_density: %.17g\n  gyroscope_random_walk: %.17g\n  update_rate: %.17g\n"
      "  time_offset: %.17g\n",
      imu.accelerometer_noise_density, imu.accelerometer_random_walk, imu.gyroscope_noise_density,
      imu.gyroscope_random_walk, imu.update_rate_hz, imu.time_offset_s);
  if (!imu.rostopic.empty()) std::fprintf(f.get(), "  rostopic: %s\n", imu.rostopic.c_str());
  check_output(f.get(), path);
}

}  // namespace fmc
