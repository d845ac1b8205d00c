#include <apriltag/apriltag.h>
#include <apriltag/common/image_u8.h>
#include <apriltag/tag36h11.h>
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "core/calibration.hpp"
#include "core/config.hpp"
#include "core/so3.hpp"
#include "sim/bridge_renderer.hpp"
#include "sim/flight_simulation.hpp"
#include "sim/render_consistency.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

struct Detection {
  int id;
  Eigen::Vector2d corners[4];
};

std::vector<Detection> detect(const cv::Mat& image) {
  apriltag_family_t* family = tag36h11_create();
  apriltag_detector_t* detector = apriltag_detector_create();
  apriltag_detector_add_family(detector, family);
  detector->quad_decimate = 1.0;
  detector->refine_edges = 1;
  detector->nthreads = 1;
  image_u8_t im{image.cols, image.rows, static_cast<int32_t>(image.step),
                const_cast<uint8_t*>(image.data)};
  zarray_t* detections = apriltag_detector_detect(detector, &im);
  std::vector<Detection> out;
  for (int i = 0; i < zarray_size(detections); ++i) {
    apriltag_detection_t* d = nullptr;
    zarray_get(detections, i, &d);
    Detection det{d->id, {}};
    for (int k = 0; k < 4; ++k) det.corners[k] = Eigen::Vector2d(d->p[k][0], d->p[k][1]);
    out.push_back(det);
  }
  apriltag_detections_destroy(detections);
  apriltag_detector_destroy(detector);
  tag36h11_destroy(family);
  return out;
}

// The left D455 camera looking at pier 1's bundle from `distance` m at `angle` rad.
Pose camera_facing_bundle(const TagBundle& bundle, double distance, double angle) {
  const Eigen::Matrix3d R_wb = bundle.T_world_bundle.q.toRotationMatrix();
  const Eigen::Vector3d normal = R_wb.col(2);  // out of the tags
  const Eigen::Vector3d up = R_wb.col(1);
  const Eigen::Vector3d towards = Eigen::AngleAxisd(angle, up) * normal;
  const Eigen::Vector3d position = bundle.T_world_bundle.p + distance * towards;
  // Camera z looks at the bundle, y down, x right.
  const Eigen::Vector3d z = -towards;
  const Eigen::Vector3d x = (-up).cross(z).normalized();
  Eigen::Matrix3d R;
  R << x, z.cross(x), z;
  return Pose(position, Eigen::Quaterniond(R));
}

class Render : public ::testing::Test {
 protected:
  void SetUp() override {
    chain_ =
        read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
    world_ = make_bridge_world(BridgeWorldConfig{});
  }
  CameraChain chain_;
  BridgeWorld world_;
};

TEST_F(Render, TagCornersMatchLibapriltagDetections) {
  const CameraModel camera(chain_.cameras[0]);
  const TagBundle& bundle = world_.true_tags.bundles[1];
  for (const char* lighting : {"cloudy", "sunny"}) {
    RenderSettings settings;
    settings.lighting = lighting;
    const BridgeRenderer renderer(world_, settings);
    double sum_sq = 0.0;
    int corners = 0;
    for (const auto& [distance, angle] :
         {std::pair{2.0, 0.0}, std::pair{3.0, 0.5}, std::pair{1.5, -0.3}}) {
      const Pose T_world_cam = camera_facing_bundle(bundle, distance, angle);
      const cv::Mat image = renderer.render(camera, T_world_cam, 0.0, 42);
      const auto detections = detect(image);
      ASSERT_EQ(detections.size(), 4u) << lighting << " at " << distance << " m";
      const Pose T_cam_world = T_world_cam.inverse();
      for (const auto& det : detections) {
        const TagInBundle* tag = nullptr;
        for (const auto& t : bundle.tags) {
          if (t.id == det.id) tag = &t;
        }
        ASSERT_NE(tag, nullptr) << "unexpected id " << det.id;
        const double h = 0.5 * tag->size_m;
        for (const auto& [cx, cy] :
             {std::pair{-h, -h}, std::pair{h, -h}, std::pair{h, h}, std::pair{-h, h}}) {
          const Eigen::Vector3d p_world =
              bundle.T_world_bundle * (tag->T_bundle_tag * Eigen::Vector3d(cx, cy, 0.0));
          const Eigen::Vector2d truth = *camera.project(T_cam_world * p_world);
          // libapriltag puts pixel centres at +0.5 (a pixel spans [i, i+1]);
          // ours sit at integers.
          double best = 1e9;
          for (const auto& c : det.corners)
            best = std::min(best, (c - Eigen::Vector2d(0.5, 0.5) - truth).norm());
          sum_sq += best * best;
          ++corners;
        }
      }
    }
    const double rms = std::sqrt(sum_sq / corners);
    std::printf("%s: %d corners, RMS %.3f px\n", lighting, corners, rms);
    EXPECT_LT(rms, 0.3) << lighting;
  }
}

TEST_F(Render, SameSeedSameBytesDifferentSeedDifferentNoise) {
  const CameraModel camera(chain_.cameras[0]);
  const BridgeRenderer renderer(world_, RenderSettings{});
  const Pose T_world_cam = camera_facing_bundle(world_.true_tags.bundles[2], 4.0, 0.4);
  const cv::Mat a = renderer.render(camera, T_world_cam, 1.0, 7),
                b = renderer.render(camera, T_world_cam, 1.0, 7);
  const cv::Mat c = renderer.render(camera, T_world_cam, 1.0, 8);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_L1), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1), 0.0);
  cv::Scalar mean, stddev;
  cv::meanStdDev(a, mean, stddev);
  EXPECT_GT(stddev[0], 10.0) << "a textured scene, not a flat image";
}

// The river's texture moves with time (and nothing else does); with
// river_flow_mps 0 the water is still. A camera 6 m above the river looks
// down at it, beside the bridge, with the same sensor noise at both times.
TEST_F(Render, OnlyTheRiverMovesAndStillWaterDoesNot) {
  const CameraModel camera(chain_.cameras[0]);
  const double x = world_.config.river_start_m + 0.5 * world_.config.river_width_m;
  Eigen::Matrix3d R;  // camera z down, x along the bridge
  R << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const Pose over_water(Eigen::Vector3d(x, -15.0, 6.0), Eigen::Quaterniond(R));
  const Pose over_ground(Eigen::Vector3d(x - 20.0, -15.0, 6.0), Eigen::Quaterniond(R));
  BridgeWorldConfig still = world_.config;
  still.river_flow_mps = 0.0;
  const BridgeWorld still_world = make_bridge_world(still);
  const BridgeRenderer flowing(world_, RenderSettings{}), calm(still_world, RenderSettings{});
  const auto change = [&](const BridgeRenderer& r, const Pose& T_world_cam) {
    return cv::norm(r.render(camera, T_world_cam, 10.0, 5), r.render(camera, T_world_cam, 12.0, 5),
                    cv::NORM_L1) /
           (camera.width() * camera.height());
  };
  EXPECT_GT(change(flowing, over_water), 1.0) << "DN per pixel";
  EXPECT_EQ(change(calm, over_water), 0.0);
  EXPECT_EQ(change(flowing, over_ground), 0.0);
}

// The ray-cast ground truth the frontend tests use: the ground below, a
// bundle's sheet straight ahead, nothing (sky) straight up from above the deck.
TEST_F(Render, DistanceAlongARayIsTheFirstSurface) {
  const BridgeRenderer renderer(world_, RenderSettings{});
  const Eigen::Vector3d open_field(world_.config.takeoff.x() - 20.0, 30.0, 3.0);
  const auto down = renderer.distance_along(open_field, -Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(down.has_value());
  EXPECT_NEAR(*down, 3.0, 1e-9);
  EXPECT_FALSE(renderer.distance_along(Eigen::Vector3d(0.0, 0.0, 50.0), Eigen::Vector3d::UnitZ())
                   .has_value());
  const Pose& T_world_bundle = world_.true_tags.bundles[1].T_world_bundle;
  const Eigen::Vector3d normal = T_world_bundle.q * Eigen::Vector3d::UnitZ();
  const auto to_sheet = renderer.distance_along(T_world_bundle.p + 2.0 * normal, -3.0 * normal);
  ASSERT_TRUE(to_sheet.has_value());
  EXPECT_NEAR(*to_sheet, 2.0, 1e-9);
}

// A turn in place moves every pixel by the rotation alone: the second view,
// warped back through it, must agree with the first (but at sharp edges,
// which the warp's interpolation blurs). Far ground seen at
// a grazing angle is where an under-filtered texture aliases and flickers
// from view to view, giving KLT corners that are not points of the scene.
TEST_F(Render, TurnInPlaceRendersConsistently) {
  const CameraModel camera(chain_.cameras[0]);
  RenderSettings settings;
  settings.lighting = "cloudy";
  settings.noise = false;
  const BridgeRenderer renderer(world_, settings);
  // 10 m up beside the bridge, looking out over the field (the flights' turn).
  const Eigen::Vector3d position(60.0, -8.0, 10.2);
  Eigen::Matrix3d R;  // camera z along -y (level), y down
  R << -1, 0, 0, 0, 0, -1, 0, -1, 0;
  const Pose T_world_a(position, Eigen::Quaterniond(R));
  const Pose T_world_b(position, Eigen::Quaterniond(Eigen::AngleAxisd(3.0 * M_PI / 180.0,
                                                                      Eigen::Vector3d::UnitZ())) *
                                     T_world_a.q);
  const cv::Mat a = renderer.render(camera, T_world_a, 0.0, 1);
  const cv::Mat b = renderer.render(camera, T_world_b, 0.0, 1);
  const Eigen::Matrix3d R_a_b = (T_world_a.q.conjugate() * T_world_b.q).toRotationMatrix();
  int valid = 0, disagree = 0;
  double sum = 0.0;
  for (int y = 0; y < b.rows; ++y) {
    for (int x = 0; x < b.cols; ++x) {
      const auto p = camera.project(R_a_b * camera.ray({double(x), double(y)}));
      if (!p || p->x() < 0 || p->y() < 0 || p->x() > a.cols - 2 || p->y() > a.rows - 2) continue;
      const int u = static_cast<int>(p->x()), v = static_cast<int>(p->y());
      const double fx = p->x() - u, fy = p->y() - v;
      const auto at = [&](int r, int c) { return static_cast<double>(a.at<unsigned char>(r, c)); };
      const double warped = (1 - fy) * ((1 - fx) * at(v, u) + fx * at(v, u + 1)) +
                            fy * ((1 - fx) * at(v + 1, u) + fx * at(v + 1, u + 1));
      const double difference = std::abs(warped - b.at<unsigned char>(y, x));
      ++valid;
      sum += difference;
      disagree += difference > 16.0;
    }
  }
  const double fraction = static_cast<double>(disagree) / valid;
  std::printf("rotated views: %d pixels, mean difference %.3f DN, %.3f %% differ by > 16 DN\n",
              valid, sum / valid, 100.0 * fraction);
  ASSERT_GT(valid, 300000);
  // Measured 0.26 DN and 0.56 % (sharp edges, through the bilinear warp);
  // with the grazing footprint capped at 5x (aliasing far ground) it was
  // 0.46 DN and 0.97 %.
  EXPECT_LT(sum / valid, 0.35);
  EXPECT_LT(fraction, 0.0075);
}

// Shadow borders anti-aliased: looking down at the sunlit ground with the
// deck's shadow across it, a camera moved by 0.3 px renders the same ground
// shifted by 0.3 px. Pixel-centre samples put the border's step on whole
// pixels in each image (a border pixel flips fully from lit to shadow, or
// not); antialias_shading grades it by the pixel's lit fraction, so the
// bilinear warp of one image predicts the other.
TEST_F(Render, ShadowBordersMoveBySubpixelSteps) {
  const CameraModel camera(chain_.cameras[0]);
  const auto difference = [&](bool antialias, double threshold_dn) {
    RenderSettings settings;
    settings.lighting = "sunny";
    settings.noise = false;
    settings.glare = 0.0;
    settings.exposure = 0.6;
    settings.antialias_shading = antialias;
    const BridgeRenderer renderer(world_, settings);
    Eigen::Matrix3d R;  // camera z down, x along the bridge
    R << 1, 0, 0, 0, -1, 0, 0, 0, -1;
    const double height = 3.0;
    const Pose T_world_a(Eigen::Vector3d(60.0, -9.4, height), Eigen::Quaterniond(R));
    const double shift_m = 0.3 * height / 430.0;  // 0.3 px on the ground
    // Across the shadow border (along the image's y axis).
    const Pose T_world_b(T_world_a.p + Eigen::Vector3d(0.0, shift_m, 0.0), T_world_a.q);
    const cv::Mat a = renderer.render(camera, T_world_a, 0.0, 1);
    const cv::Mat b = renderer.render(camera, T_world_b, 0.0, 1);
    int off = 0, valid = 0;
    for (int y = 0; y < b.rows; ++y) {
      for (int x = 0; x < b.cols; ++x) {
        // B's pixel on the ground, seen from A.
        const Eigen::Vector3d ray = T_world_b.q * camera.ray({double(x), double(y)});
        const Eigen::Vector3d ground = T_world_b.p - (T_world_b.p.z() / ray.z()) * ray;
        const auto p = camera.project(T_world_a.inverse() * ground);
        if (!p || p->x() < 0 || p->y() < 0 || p->x() > a.cols - 2 || p->y() > a.rows - 2) continue;
        const int u = static_cast<int>(p->x()), v = static_cast<int>(p->y());
        const double fx = p->x() - u, fy = p->y() - v;
        const auto at = [&](int r, int c) { return double(a.at<unsigned char>(r, c)); };
        const double warped = (1 - fy) * ((1 - fx) * at(v, u) + fx * at(v, u + 1)) +
                              fy * ((1 - fx) * at(v + 1, u) + fx * at(v + 1, u + 1));
        // The lit-shadow contrast here is ~26 DN.
        off += std::abs(warped - b.at<unsigned char>(y, x)) > threshold_dn;
        ++valid;
      }
    }
    EXPECT_GT(valid, 300000);
    return off;
  };
  // Off by half the contrast or more: a border pixel that flipped whole.
  // Measured 211 aliased, 4 anti-aliased (8 DN: 515 / 82; a 4 x 4 grid
  // grades the border in quarter pixels).
  const int aliased = difference(false, 12.0), antialiased = difference(true, 12.0);
  std::printf("ground shifted 0.3 px: %d pixels off the warp by > 12 DN aliased, %d anti-aliased\n",
              aliased, antialiased);
  // The border crosses the image (848 px): about a third of its pixels flip.
  EXPECT_GT(aliased, 100);
  EXPECT_LT(antialiased, aliased / 10);
}

// A turn in place moves every pixel's content by the rotation's homography,
// whatever its depth. The sunny Zigzag's hover turn at 10 m (199.9 s: the far
// field and the horizon in view), the camera turned by 5 mrad (2 px):
// corners tracked at the finest level from their true pixels stay there with
// the shading anti-aliased. Pixel-centre samples draw the grass/gravel
// border, the end of the range and the fading of the ground's patches as
// steps fixed to the pixel grid: corners that do not turn with the camera
// (experiments/stereo_truth --rotation-check).
TEST_F(Render, TheFarFieldTurnsWithTheCamera) {
  const auto error_p90_px = [&](bool antialias) {
    SimulationConfig config = read_simulation_config(
        ConfigNode::load_file(std::string(FMC_SOURCE_DIR) + "/configs/sim/zigzag_sunny.yaml"));
    config.render.noise = false;
    config.render.antialias_shading = antialias;
    const SimulatedFlight flight(config, 200.0);
    const auto f = static_cast<std::size_t>(199.9 * config.camera_rate_hz);
    const CameraModel camera(config.cameras.cameras[0]);
    const BridgeRenderer renderer(flight.world(), config.render);
    std::vector<double> errors;
    for (const Eigen::Vector2d& e :
         turned_view_corner_offsets(renderer, camera, flight.camera_pose(f, 0), 0.0, 0.005, 1))
      errors.push_back(e.norm());
    EXPECT_GT(errors.size(), 30u);
    const auto at = errors.begin() + static_cast<long>(0.9 * static_cast<double>(errors.size()));
    std::nth_element(errors.begin(), at, errors.end());
    return *at;
  };
  const double aliased = error_p90_px(false), antialiased = error_p90_px(true);
  std::printf(
      "turned 2 px: 90 %% of the corners within %.3f px of their true pixels aliased, "
      "%.3f px anti-aliased\n",
      aliased, antialiased);
  // Noise-free, a window translating as a whole: KLT lands within a few
  // hundredths of a pixel; edge pixels are graded in quarter pixels (4 x 4
  // samples) and a few corners lie on straight edges, where the window
  // slides along the edge: 0.5 px. Measured 3.42 px aliased, 0.31 px
  // anti-aliased (3.04 px with the shadows and the grass border graded but
  // the range ending in a step and the patches vanishing in one).
  EXPECT_LT(antialiased, 0.5);
  EXPECT_GT(aliased, 3.0 * antialiased);
}

// Sunny glare: a halo where the sun is in sight, nothing when the deck hides it.
TEST_F(Render, GlareOnlyWhenTheSunIsInSight) {
  const CameraModel camera(chain_.cameras[0]);
  RenderSettings with, without;
  with.lighting = without.lighting = "sunny";
  with.noise = without.noise = false;
  without.glare = 0.0;
  with.exposure = without.exposure = 0.5;  // the sunny sky saturates at 1.0
  const BridgeRenderer glaring(world_, with), plain(world_, without);
  // Beside the bridge, the sun 10 degrees left of the image centre.
  const Eigen::Vector3d sun = with.sun_direction;
  const Eigen::Vector3d z =
      Eigen::AngleAxisd(-0.17, Eigen::Vector3d::UnitZ()) * Eigen::Vector3d(sun.x(), sun.y(), 0.3);
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Matrix3d R;
  R << x, z.normalized().cross(x), z.normalized();
  const Pose outside(Eigen::Vector3d(30.0, -30.0, 2.0), Eigen::Quaterniond(R));
  const cv::Mat a = glaring.render(camera, outside, 0.0, 1),
                b = plain.render(camera, outside, 0.0, 1);
  const auto sun_pixel = camera.project(outside.inverse().q * sun * 100.0);
  ASSERT_TRUE(sun_pixel.has_value());
  const cv::Rect halo(static_cast<int>(sun_pixel->x()) - 20, static_cast<int>(sun_pixel->y()) - 20,
                      40, 40);
  const cv::Rect far_corner(a.cols - 60, a.rows - 60, 50, 50);
  ASSERT_TRUE((halo & cv::Rect(0, 0, a.cols, a.rows)) == halo) << *sun_pixel;
  EXPECT_GT(cv::mean(a(halo))[0], cv::mean(b(halo))[0] + 5.0);
  EXPECT_GE(cv::mean(a(far_corner))[0], cv::mean(b(far_corner))[0]);
  EXPECT_LT(cv::mean(a(far_corner))[0], cv::mean(b(far_corner))[0] + 40.0);
  // Under the deck, where the sun is hidden: the very same image.
  const Pose under = camera_facing_bundle(world_.true_tags.bundles[1], 2.0, 0.0);
  EXPECT_EQ(cv::norm(glaring.render(camera, under, 0.0, 1), plain.render(camera, under, 0.0, 1),
                     cv::NORM_INF),
            0.0);
  cv::imwrite(test::temp_path("glare.png"), a);
}

}  // namespace
}  // namespace fmc
