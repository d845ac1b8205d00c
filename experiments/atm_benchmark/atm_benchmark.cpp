// Benchmark: ATM time per 848x480 stereo pair on one core (detection of both
// images and estimation, left and right sequentially), per estimator, on
// rendered views of a pier bundle at 1.5-5 m; and with the two images in
// parallel (as a run does). Prints figures; asserts nothing.
//
//   build/bin/atm_benchmark [FRAMES=60] [DECIMATE=2] [BLUR=0 (quad_sigma)] [UPSAMPLE=1]
//                          [SUBPIXEL_EDGES=0]
#include <chrono>
#include <cstdio>
#include <vector>

#include "experiments/benchmark_arguments.hpp"
#include "graph/tags/atm_estimator.hpp"
#include "sim/bridge_renderer.hpp"

int main(int argc, char** argv) {
  using namespace fmc;
  if (bench::help_requested(
          argc, argv,
          "usage: atm_benchmark [FRAMES=60] [DECIMATE=2] [BLUR=0 (quad_sigma)] [UPSAMPLE=1]\n"
          "                     [SUBPIXEL_EDGES=0]\n"
          "ATM time per 848x480 stereo pair on one core, per estimator, on rendered views\n"
          "of a pier bundle at 1.5-5 m, and with the two images in parallel.\n"))
    return 0;
  try {
    const int frames = bench::integer_argument(argc, argv, 1, "FRAMES", 60, 1, 1000000);
    const double decimate = bench::number_argument(argc, argv, 2, "DECIMATE", 2.0, 1.0, 8.0);
    const double blur = bench::number_argument(argc, argv, 3, "BLUR", 0.0, 0.0, 10.0);
    // Small tags' re-detection; edges fitted again.
    const int upsample = bench::integer_argument(argc, argv, 4, "UPSAMPLE", 1, 1, 4);
    const bool subpixel_edges =
        bench::integer_argument(argc, argv, 5, "SUBPIXEL_EDGES", 0, 0, 1) != 0;
    const CameraChain chain =
        read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
    const BridgeWorld world = make_bridge_world(BridgeWorldConfig{});
    const BridgeRenderer renderer(world, RenderSettings{});
    const TagBundle& bundle = world.true_tags.bundles[1];
    // Views of the bundle from 1.5 to 5 m at 0-50 degrees.
    std::vector<StereoFrame> views;
    for (int f = 0; f < frames; ++f) {
      const double distance = 1.5 + 3.5 * (f % 8) / 7.0, angle = 0.15 * (f % 6);
      const Eigen::Matrix3d R_wb = bundle.T_world_bundle.q.toRotationMatrix();
      const Eigen::Vector3d towards = Eigen::AngleAxisd(angle, R_wb.col(1)) * R_wb.col(2);
      const Eigen::Vector3d z = -towards, x = (-R_wb.col(1)).cross(z).normalized();
      Eigen::Matrix3d R;
      R << x, z.cross(x), z;
      const Pose T_world_body(bundle.T_world_bundle.p + distance * towards, Eigen::Quaterniond(R));
      StereoFrame frame;
      frame.t = f;
      frame.left = renderer.render(CameraModel(chain.cameras[0]),
                                   T_world_body * chain.cameras[0].T_cam_imu.inverse(), 0.0, 2 * f);
      frame.right =
          renderer.render(CameraModel(chain.cameras[1]),
                          T_world_body * chain.cameras[1].T_cam_imu.inverse(), 0.0, 2 * f + 1);
      views.push_back(frame);
    }
    std::printf(
        "ATM on %d rendered 848x480 stereo pairs (bundle at 1.5-5 m, 0-43 deg), decimate %g, "
        "blur %g, upsample %d, subpixel edges %s:\n",
        frames, decimate, blur, upsample, subpixel_edges ? "on" : "off");
    for (const bool parallel : {false, true}) {
      // Case 4 twice: the corner solve alone, and with the photometric refinement.
      for (const auto& [c, photometric] :
           {std::pair{AtmCase::kSingleTag, false}, std::pair{AtmCase::kBundleMono, false},
            std::pair{AtmCase::kBundleStereo, false}, std::pair{AtmCase::kJoint, false},
            std::pair{AtmCase::kJoint, true}}) {
        AtmSettings settings;
        settings.estimator = c;
        settings.photometric.enabled = photometric;
        settings.parallel = parallel;
        settings.detector.decimate = decimate;
        settings.detector.blur = blur;
        settings.detector.subpixel_edges = subpixel_edges;
        settings.detector.upsample = upsample;
        const AtmEstimator atm(settings, chain, world.true_tags);
        int accepted = 0;
        const auto start = std::chrono::steady_clock::now();
        for (const auto& v : views) accepted += atm.process(v).accepted();
        const double ms =
            1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() /
            frames;
        const std::string name = std::string(to_string(c)) + (c != AtmCase::kJoint ? ""
                                                              : photometric        ? "+photo"
                                                                                   : "");
        std::printf("  %-13s %-22s %6.2f ms per stereo pair (%d/%d accepted)\n", name.c_str(),
                    parallel ? "left || right" : "one core", ms, accepted, frames);
      }
    }
    std::printf("target: under 15 ms per pair on one core\n");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "atm_benchmark: error: %s\n", e.what());
    return 1;
  }
}
