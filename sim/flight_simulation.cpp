#include "sim/flight_simulation.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <memory>
#include <opencv2/imgcodecs.hpp>

#include "core/error.hpp"
#include "frontends/ros_bag.hpp"
#include "frontends/rosbag2_writer.hpp"
#include "sim/euroc_writer.hpp"

namespace fmc {

Eigen::Matrix3d d455_R_body_imu() {
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();  // imu x: right
  R.col(1) = -Eigen::Vector3d::UnitZ();  // imu y: down
  R.col(2) = Eigen::Vector3d::UnitX();   // imu z: forward
  return R;
}

SimulationConfig read_simulation_config(const ConfigNode& root) {
  root.expect_keys({"world", "flight", "camera", "imu", "render", "seed", "faults"});
  SimulationConfig c;
  c.seed = static_cast<unsigned long long>(root.get_or("seed", 1));
  if (const auto w = root.find("world")) c.world = read_bridge_world_config(*w);
  c.world.seed = c.seed;
  const ConfigNode flight = root["flight"];
  std::vector<std::string> keys = flight_pattern_keys();
  keys.insert(keys.end(), {"cruise_speed_mps", "min_segment_s", "still_start_s", "still_end_s",
                           "yaw_rate_dps", "takeoff_yaw_deg", "land_facing_takeoff"});
  flight.expect_keys(keys);
  c.pattern = read_flight_pattern(flight);
  c.dynamics.cruise_speed_mps = flight.get_or("cruise_speed_mps", c.dynamics.cruise_speed_mps);
  c.dynamics.min_segment_s = flight.get_or("min_segment_s", c.dynamics.min_segment_s);
  c.dynamics.still_start_s = flight.get_or("still_start_s", c.dynamics.still_start_s);
  c.dynamics.still_end_s = flight.get_or("still_end_s", c.dynamics.still_end_s);
  c.dynamics.yaw_rate_dps = flight.get_or("yaw_rate_dps", c.dynamics.yaw_rate_dps);
  if (!(c.dynamics.yaw_rate_dps > 0.0)) flight["yaw_rate_dps"].fail("must be positive");
  c.dynamics.land_facing_takeoff =
      flight.get_or("land_facing_takeoff", c.dynamics.land_facing_takeoff);
  c.takeoff_yaw_rad = flight.get_or("takeoff_yaw_deg", 0.0) * M_PI / 180.0;
  if (c.dynamics.still_start_s < 2.0)
    flight["still_start_s"].fail("needs at least 2 s at rest for initialisation");
  if (!(c.dynamics.cruise_speed_mps > 0.0)) flight["cruise_speed_mps"].fail("must be positive");

  const ConfigNode camera = root["camera"];
  camera.expect_keys({"camchain", "rate_hz"});
  c.cameras =
      read_camchain_file(resolve_path(root.directory(), camera.get<std::string>("camchain")));
  if (c.cameras.cameras.size() < 2) camera["camchain"].fail("the stereo rig needs cam0 and cam1");
  c.camera_rate_hz = camera.get_or("rate_hz", c.camera_rate_hz);
  if (!(c.camera_rate_hz > 0.0)) camera["rate_hz"].fail("must be positive");

  const ConfigNode imu = root["imu"];
  imu.expect_keys({"calibration", "initial_gyro_bias", "initial_accel_bias", "noise"});
  c.imu_calibration = read_imu_calibration_file(
      resolve_path(root.directory(), imu.get<std::string>("calibration")));
  c.imu.rate_hz = c.imu_calibration.update_rate_hz;
  c.imu.noise = c.imu_calibration;
  if (const auto b = imu.find("initial_gyro_bias")) {
    const auto v = b->as_numbers(3);
    c.imu.initial_gyro_bias = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (const auto b = imu.find("initial_accel_bias")) {
    const auto v = b->as_numbers(3);
    c.imu.initial_accel_bias = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  c.imu.add_noise = imu.get_or("noise", true);
  c.imu.seed = c.seed;
  c.imu.R_body_imu = d455_R_body_imu();
  if (const auto r = root.find("render")) c.render = read_render_settings(*r);
  return c;
}

namespace {

Pose takeoff_pose(const SimulationConfig& c) {
  return Pose(c.world.takeoff,
              Eigen::Quaterniond(Eigen::AngleAxisd(c.takeoff_yaw_rad, Eigen::Vector3d::UnitZ())));
}

}  // namespace

SimulatedFlight::SimulatedFlight(SimulationConfig config, double duration_s)
    : config_(std::move(config)),
      world_(make_bridge_world(config_.world)),
      path_(flight_segments(config_.pattern), takeoff_pose(config_), config_.dynamics) {
  const SimulationConfig& c = config_;
  end_s_ = duration_s > 0.0 ? std::min(duration_s, path_.duration_s()) : path_.duration_s();
  const SimulatedImu imu = simulate_imu(path_, c.imu);
  const Pose T_body_imu(Eigen::Vector3d::Zero(), Eigen::Quaterniond(c.imu.R_body_imu));
  for (std::size_t k = 0;
       k < imu.samples.size() && ns_to_seconds(imu.samples[k].t) <= end_s_ + 1e-9; ++k) {
    const KinematicState s = path_.state(ns_to_seconds(imu.samples[k].t));
    ImuSample sample = imu.samples[k];
    sample.t += c.epoch_ns;
    imu_.push_back(sample);
    if (!states_.empty())
      path_length_m_ += (s.T_world_body.p - states_.back().T_world_body.p).norm();
    states_.push_back({sample.t, s.T_world_body * T_body_imu, s.v_world, imu.biases[k].gyro_bias,
                       imu.biases[k].accel_bias});
  }
  frames_ = static_cast<std::size_t>(std::floor(end_s_ * c.camera_rate_hz)) + 1;
  renderer_ = std::make_unique<BridgeRenderer>(world_, c.render);
  for (int i = 0; i < 2; ++i) models_.emplace_back(c.cameras.cameras[static_cast<std::size_t>(i)]);
}

TimeNs SimulatedFlight::frame_stamp(std::size_t f) const {
  return config_.epoch_ns +
         static_cast<TimeNs>(std::llround(static_cast<double>(f) * 1e9 / config_.camera_rate_hz));
}

Pose SimulatedFlight::camera_pose(std::size_t f, int camera) const {
  const SimulationConfig& c = config_;
  const CameraCalibration& cal = c.cameras.cameras[static_cast<std::size_t>(camera)];
  const double t_s = ns_to_seconds(frame_stamp(f) - c.epoch_ns);
  const KinematicState s = path_.state(t_s + cal.timeshift_cam_imu_s);
  const Pose T_body_imu(Eigen::Vector3d::Zero(), Eigen::Quaterniond(c.imu.R_body_imu));
  return s.T_world_body * T_body_imu * cal.T_cam_imu.inverse();
}

cv::Mat SimulatedFlight::render(std::size_t f, int camera) const {
  const SimulationConfig& c = config_;
  const double t_s = ns_to_seconds(frame_stamp(f) - c.epoch_ns);
  return renderer_->render(models_[static_cast<std::size_t>(camera)], camera_pose(f, camera), t_s,
                           c.seed * 1000003ull + f * 2 + static_cast<unsigned long long>(camera));
}

std::pair<cv::Mat, cv::Mat> SimulatedFlight::render_stereo(std::size_t f) const {
  auto right = std::async(std::launch::async, [&] { return render(f, 1); });
  cv::Mat left = render(f, 0);
  return {std::move(left), right.get()};
}

SimulationSummary write_simulated_flight(const SimulationConfig& c, const std::string& directory,
                                         double duration_s, bool images,
                                         const SimulationProgress& progress,
                                         const SimulationBags& bags) {
  const SimulatedFlight flight(c, duration_s);
  SimulationSummary summary;
  summary.duration_s = flight.duration_s();
  summary.path_length_m = flight.path_length_m();
  const EurocLayout layout(directory);
  std::filesystem::create_directories(directory);
  const auto& samples = flight.imu();
  const auto& states = flight.ground_truth();
  std::unique_ptr<RosBagWriter> bag;
  std::unique_ptr<Ros2BagWriter> bag2;
  if (!bags.ros1_bag.empty()) bag = std::make_unique<RosBagWriter>(bags.ros1_bag);
  if (!bags.ros2_directory.empty())
    bag2 = std::make_unique<Ros2BagWriter>(bags.ros2_directory, bags.ros2_storage);
  // The same messages into each bag.
  std::vector<SensorBagWriter*> writers;
  if (bag) writers.push_back(bag.get());
  if (bag2) writers.push_back(bag2.get());
  const auto each_bag = [&](const auto& write) {
    for (SensorBagWriter* w : writers) write(*w);
  };
  each_bag([&](SensorBagWriter& b) {
    for (const auto& sample : samples) b.write_imu("/imu0", sample, "imu0");
    for (std::size_t k = 0; k < states.size(); k += 2)
      b.write_pose("/groundtruth", states[k].t, states[k].T_world_body, "world");
  });
  write_euroc_imu(layout.imu_csv(), samples);
  write_euroc_groundtruth(layout.groundtruth_csv(), states);
  summary.imu_samples = samples.size();
  // The calibration names the topics of the bag written beside it.
  CameraChain cameras = c.cameras;
  for (std::size_t i = 0; i < cameras.cameras.size(); ++i)
    cameras.cameras[i].rostopic = "/cam" + std::to_string(i) + "/image_raw";
  ImuCalibration imu = c.imu_calibration;
  imu.rostopic = "/imu0";
  write_camchain_file(directory + "/camchain.yaml", cameras);
  write_imu_calibration_file(directory + "/imu.yaml", imu);
  write_tag_map_file(directory + "/tag_map.yaml", flight.world().mapped_tags);
  write_tag_map_file(directory + "/tag_map_true.yaml", flight.world().true_tags);

  const std::size_t frames = flight.frames();
  std::vector<ImageEntry> entries[2];
  const auto start = std::chrono::steady_clock::now();
  if (images) {
    for (int i = 0; i < 2; ++i) std::filesystem::create_directories(layout.camera_dir(i) + "/data");
  }
  for (std::size_t f = 0; f < frames; ++f) {
    const TimeNs stamp = flight.frame_stamp(f);
    const std::string name = std::to_string(stamp) + ".png";
    for (int i = 0; i < 2; ++i) entries[i].push_back({stamp, name});
    if (images) {
      const std::pair<cv::Mat, cv::Mat> stereo = flight.render_stereo(f);
      const cv::Mat& left = stereo.first;
      const cv::Mat& right = stereo.second;
      int i = 0;
      for (const cv::Mat* image : {&left, &right}) {
        const std::string file = layout.camera_dir(i++) + "/data/" + name;
        if (!cv::imwrite(file, *image)) throw InputError(file + ": cannot write image");
      }
      each_bag([&](SensorBagWriter& b) {
        b.write_image("/cam0/image_raw", stamp, left, "cam0");
        b.write_image("/cam1/image_raw", stamp, right, "cam1");
      });
    }
    if (progress) progress(f, frames);
  }
  summary.render_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (images) {
    for (int i = 0; i < 2; ++i) write_euroc_image_list(layout.camera_csv(i), entries[i]);
    summary.stereo_frames = frames;
  }
  if (bag) bag->close();
  if (bag2) bag2->close();
  return summary;
}

}  // namespace fmc
