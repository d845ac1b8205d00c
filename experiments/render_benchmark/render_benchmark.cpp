// Benchmark: rendered stereo frames per second of the bridge simulator on this
// machine (both cameras in parallel, as `fmc-svil simulate` renders them), and
// the size on disk of a whole Zigzag flight estimated from the PNGs written.
// Prints figures; asserts nothing. Optionally writes one left image per
// lighting preset (docs/).
//
//   build/bin/render_benchmark [FRAMES=60] [DOCS_DIR]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <future>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "experiments/benchmark_arguments.hpp"
#include "sim/flight_simulation.hpp"

int main(int argc, char** argv) {
  using namespace fmc;
  if (bench::help_requested(argc, argv,
                            "usage: render_benchmark [FRAMES=60] [DOCS_DIR]\n"
                            "Stereo frames per second of the bridge renderer (sunny and cloudy),\n"
                            "a checksum of the pixels and the size of a flight on disk;\n"
                            "with DOCS_DIR, one left image per lighting preset.\n"))
    return 0;
  try {
    const int frames = bench::integer_argument(argc, argv, 1, "FRAMES", 60, 1, 1000000);
    const std::string docs = argc > 2 ? argv[2] : "";
    for (const char* preset : {"zigzag_sunny", "zigzag_cloudy"}) {
      const SimulationConfig config = read_simulation_config(
          ConfigNode::load_file(std::string(FMC_SOURCE_DIR) + "/configs/sim/" + preset + ".yaml"));
      const BridgeWorld world = make_bridge_world(config.world);
      const FlightPath path(
          flight_segments(config.pattern),
          Pose(config.world.takeoff, Eigen::Quaterniond(Eigen::AngleAxisd(
                                         config.takeoff_yaw_rad, Eigen::Vector3d::UnitZ()))),
          config.dynamics);
      const BridgeRenderer renderer(world, config.render);
      const CameraModel left(config.cameras.cameras[0]), right(config.cameras.cameras[1]);
      const Pose T_body_imu(Eigen::Vector3d::Zero(), Eigen::Quaterniond(config.imu.R_body_imu));
      const auto camera_pose = [&](int i, double t) {
        return path.state(t).T_world_body * T_body_imu *
               config.cameras.cameras[static_cast<std::size_t>(i)].T_cam_imu.inverse();
      };
      // Warm up: ray tables, noise tables, scratch buffers, caches and clocks.
      for (int w = 0; w < 4; ++w) {
        renderer.render(left, camera_pose(0, 10.0 * w), 0.0, 1);
        renderer.render(right, camera_pose(1, 10.0 * w), 0.0, 1);
      }
      // Frames spread over the flight, so the views vary.
      std::vector<double> stamps;
      for (int f = 0; f < frames; ++f) stamps.push_back(path.duration_s() * (f + 0.5) / frames);
      std::size_t png_bytes = 0;
      const auto start = std::chrono::steady_clock::now();
      double encode_s = 0.0;
      // FNV-1a over every rendered byte: an optimisation of the renderer that
      // claims to change no pixel must leave it unchanged.
      unsigned long long checksum = 0xCBF29CE484222325ull;
      const auto digest = [&checksum](const cv::Mat& image) {
        for (int row = 0; row < image.rows; ++row) {
          const unsigned char* p = image.ptr<unsigned char>(row);
          for (int i = 0; i < image.cols; ++i) checksum = (checksum ^ p[i]) * 0x100000001B3ull;
        }
      };
      for (int f = 0; f < frames; ++f) {
        const double t = stamps[static_cast<std::size_t>(f)];
        auto r = std::async(std::launch::async, [&] {
          return renderer.render(right, camera_pose(1, t), t, 2 * f + 1);
        });
        const cv::Mat l = renderer.render(left, camera_pose(0, t), t, 2 * f);
        const cv::Mat rr = r.get();
        const auto encode_start = std::chrono::steady_clock::now();
        digest(l);
        digest(rr);
        std::vector<unsigned char> buffer;
        cv::imencode(".png", l, buffer);
        png_bytes += buffer.size();
        cv::imencode(".png", rr, buffer);
        png_bytes += buffer.size();
        encode_s +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - encode_start).count();
      }
      const double total =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double render_s = total - encode_s;
      const double flight_frames = path.duration_s() * config.camera_rate_hz;
      const double imu_bytes =
          path.duration_s() * 200.0 * 140.0 * 2.0;  // imu0 + ground truth CSV lines
      std::printf(
          "%s: %d stereo frames, %.1f stereo frames/s rendered on 2 threads (%.1f with PNG "
          "encoding; "
          "real time is 30)\n",
          preset, frames, frames / render_s, frames / total);
      std::printf("  checksum of the rendered frames: %016llx\n", checksum);
      std::printf(
          "  Zigzag flight: %.0f s, %.0f stereo frames, about %.0f MiB on disk (%.1f KiB per "
          "PNG)\n",
          path.duration_s(), flight_frames,
          (flight_frames * png_bytes / frames + imu_bytes) / (1024.0 * 1024.0),
          png_bytes / (2048.0 * frames));
      if (!docs.empty()) {
        // A view under the bridge towards the first pier's bundle.
        std::filesystem::create_directories(docs);
        Eigen::Matrix3d R;
        R << Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(1, 0, 0);
        const Pose T_world_cam(Eigen::Vector3d(14.0, -1.5, 4.0), Eigen::Quaterniond(R));
        const std::string file = docs + "/render_" + config.render.lighting + ".png";
        cv::imwrite(file, renderer.render(left, T_world_cam, 0.0, 3));
        std::printf("  wrote %s\n", file.c_str());
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "render_benchmark: error: %s\n", e.what());
    return 1;
  }
}
