// libapriltag through TagDetector: the upstream test photos with their
// expected corners (real images), and the corner order and pixel convention
// on rendered tags.
#include "frontends/tag_detector.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "core/calibration.hpp"
#include "frontends/tag_pose.hpp"
#include "sim/bridge_renderer.hpp"
#include "sim/lab_scene.hpp"

namespace fmc {
namespace {

const std::string kPhotos = std::string(FMC_SHARED_DIR) + "/data/real/apriltag";

struct Expected {
  int id;
  Eigen::Vector2d corners[4];
};

std::vector<Expected> read_expected(const std::string& path) {
  std::vector<Expected> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    Expected e{};
    double v[8];
    if (std::sscanf(line.c_str(), "%d, (%lf %lf), (%lf %lf), (%lf %lf), (%lf %lf)", &e.id, &v[0],
                    &v[1], &v[2], &v[3], &v[4], &v[5], &v[6], &v[7]) != 9)
      continue;
    for (int k = 0; k < 4; ++k) e.corners[k] = Eigen::Vector2d(v[2 * k], v[2 * k + 1]);
    out.push_back(e);
  }
  return out;
}

// The expected corners are those of full resolution without edge refinement
// (2 corrected bits): with these settings Debian's 3.3 reproduces them to
// 0.14 px at worst (with refinement they move by up to 0.7 px).
// The largest corner distance of each expected tag to its nearest detection
// of the same id, per photo, with `settings`; fails the test when an expected
// id is missing.
std::vector<std::vector<double>> photo_corner_distances(const TagDetectorSettings& settings) {
  const TagDetector detector(settings);
  std::vector<std::vector<double>> out;
  int photos = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kPhotos)) {
    if (entry.path().extension() != ".jpg") continue;
    ++photos;
    const cv::Mat image = cv::imread(entry.path().string(), cv::IMREAD_GRAYSCALE);
    if (image.empty()) {
      ADD_FAILURE() << entry.path() << " does not load";
      continue;
    }
    const auto expected =
        read_expected(entry.path().string().substr(0, entry.path().string().size() - 4) + ".txt");
    EXPECT_FALSE(expected.empty()) << entry.path();
    const auto detections = detector.detect(image);
    out.emplace_back();
    for (const auto& e : expected) {
      double best = 1e9;  // the detection of this id nearest to the expected corners
      for (const auto& d : detections) {
        if (d.id != e.id) continue;
        double distance = 0.0;
        for (int k = 0; k < 4; ++k)  // theirs: libapriltag pixel centres at +0.5
          distance = std::max(distance, (d.corners[static_cast<std::size_t>(k)] +
                                         Eigen::Vector2d(0.5, 0.5) - e.corners[k])
                                            .norm());
        best = std::min(best, distance);
      }
      EXPECT_LT(best, 1e9) << entry.path().filename() << ": id " << e.id << " not detected";
      out.back().push_back(best);
    }
    std::printf("%s: %zu expected, %zu detected, worst corner %.3f px\n",
                entry.path().filename().c_str(), expected.size(), detections.size(),
                *std::max_element(out.back().begin(), out.back().end()));
  }
  EXPECT_EQ(photos, 3);
  return out;
}

TEST(TagDetector, UpstreamTestPhotosGiveTheExpectedCorners) {
  if (!std::filesystem::exists(kPhotos)) GTEST_SKIP() << kPhotos << " is absent";
  TagDetectorSettings settings;
  settings.decimate = 1.0;
  settings.refine_edges = false;
  settings.max_hamming = 2;
  // (The expected corners are libapriltag's unrefined ones: its own edge
  // refinement moves them by up to 2.3 px on these photos, so they cannot
  // judge a refinement.)
  for (const auto& photo : photo_corner_distances(settings)) {
    for (const double d : photo) EXPECT_LT(d, 0.2);
  }
}

// Corner k of each detection is tag-frame corner k of the map's tag.
TEST(TagDetector, CornerOrderFollowsTheTagFrame) {
  const CameraChain chain =
      read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
  const BridgeWorld world = make_bridge_world(BridgeWorldConfig{});
  const CameraModel camera(chain.cameras[0]);
  const TagBundle& bundle = world.true_tags.bundles[1];
  RenderSettings render;
  render.noise = false;
  const BridgeRenderer renderer(world, render);
  const TagDetector detector{TagDetectorSettings{}};
  for (const double yaw : {0.0, 0.6}) {
    // 2 m in front of the bundle, turned by `yaw` about the bundle's y axis.
    const Eigen::Matrix3d R_wb = bundle.T_world_bundle.q.toRotationMatrix();
    const Eigen::Vector3d towards = Eigen::AngleAxisd(yaw, R_wb.col(1)) * R_wb.col(2);
    const Eigen::Vector3d z = -towards, x = (-R_wb.col(1)).cross(z).normalized();
    Eigen::Matrix3d R;
    R << x, z.cross(x), z;
    const Pose T_world_cam(bundle.T_world_bundle.p + 2.0 * towards, Eigen::Quaterniond(R));
    const auto detections = detector.detect(renderer.render(camera, T_world_cam, 0.0, 1));
    ASSERT_EQ(detections.size(), 4u);
    int unknown = 0;
    const auto observations = observe_tags(detections, 0, camera, world.true_tags, &unknown);
    ASSERT_EQ(observations.size(), 4u);
    EXPECT_EQ(unknown, 0);
    for (const auto& o : observations) {
      const TagInBundle& tag = bundle.tags[o.tag];
      const double h = 0.5 * tag.size_m;
      const Eigen::Vector3d corners[4] = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
      for (std::size_t k = 0; k < 4; ++k) {
        const Eigen::Vector2d truth = *camera.project(
            T_world_cam.inverse() * (bundle.T_world_bundle * (tag.T_bundle_tag * corners[k])));
        EXPECT_LT((o.detection.corners[k] - truth).norm(), 0.5)
            << "tag " << tag.id << " corner " << k;
      }
      // The IPPE pose of each tag is its true pose to a few millimetres at 2 m.
      const PlanarTagPose pose = estimate_tag_pose(o, tag.size_m);
      const Pose T_cam_tag_true = T_world_cam.inverse() * bundle.T_world_bundle * tag.T_bundle_tag;
      EXPECT_LT((pose.T_cam_tag.p - T_cam_tag_true.p).norm(), 0.01) << tag.id;
      EXPECT_GE(pose.ambiguity_ratio(), 1.0);
    }
  }
}

// min_white_black_diff reaches libapriltag: the bundle at 2 m is found at
// full contrast whatever the threshold, and with its contrast cut to a tenth
// (black and white ~15 grey levels apart) only below that difference.
TEST(TagDetector, MinimumContrastDropsFaintQuads) {
  const CameraChain chain =
      read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
  const BridgeWorld world = make_bridge_world(BridgeWorldConfig{});
  const TagBundle& bundle = world.true_tags.bundles[1];
  RenderSettings render;
  render.noise = false;
  const BridgeRenderer renderer(world, render);
  const Eigen::Matrix3d R_wb = bundle.T_world_bundle.q.toRotationMatrix();
  Eigen::Matrix3d R;  // looking along the bundle's -z, image x along -y_bundle
  R << -R_wb.col(1).cross(-R_wb.col(2)).normalized(), Eigen::Vector3d::Zero(), -R_wb.col(2);
  R.col(1) = R.col(2).cross(R.col(0));
  const Pose T_world_cam(bundle.T_world_bundle.p + 2.0 * R_wb.col(2), Eigen::Quaterniond(R));
  const cv::Mat image = renderer.render(CameraModel(chain.cameras[0]), T_world_cam, 0.0, 1);
  cv::Mat faint;
  image.convertTo(faint, CV_8U, 0.1, 115.0);  // 128 + 0.1 (v - 128)
  const auto detect = [](const cv::Mat& img, int min_difference) {
    TagDetectorSettings settings;
    settings.min_white_black_diff = min_difference;
    return TagDetector(settings).detect(img).size();
  };
  EXPECT_EQ(detect(image, 5), 4u);
  EXPECT_EQ(detect(image, 30), 4u);
  EXPECT_EQ(detect(faint, TagDetectorSettings{}.min_white_black_diff), 4u);
  EXPECT_EQ(detect(faint, 30), 0u);
}

// Corner RMS against the projected truth of the lab bundle's 160 mm tags at
// 5 m (14 px: 1.7 px cells), over `frames` noisy frames at each angle; every
// tag must be found in every frame. Also the mean error along the outward
// direction from the tag's centre (libapriltag 3.3's bias).
struct CornerError {
  double rms = 0.0;
  double outward = 0.0;
};

CornerError lab_corner_error(const TagDetectorSettings& settings, int frames,
                             const std::vector<double>& angles_deg = {0.0, 40.0},
                             bool every_tag = true) {
  const CameraChain chain =
      read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
  const CameraModel camera(chain.cameras[0]);
  const LabSceneConfig scene;
  const BridgeWorld world = make_lab_world(scene);
  RenderSettings render;
  render.lighting = "cloudy";
  render.tag_samples = 12;
  const BridgeRenderer renderer(world, render);
  const TagDetector detector(settings);
  const TagBundle& bundle = world.true_tags.bundles[0];
  double sum_sq = 0.0, sum_outward = 0.0;
  int corners = 0;
  for (const double angle_deg : angles_deg) {
    const Pose T_world_cam =
        lab_station(scene, 5.0, angle_deg * M_PI / 180.0, Eigen::Vector3d::Zero()) *
        chain.cameras[0].T_cam_imu.inverse();
    const cv::Mat radiance = renderer.render_radiance(camera, T_world_cam, 0.0);
    for (int f = 0; f < frames; ++f) {
      const auto detections = detector.detect(renderer.expose(radiance, 100 + f));
      if (every_tag) {
        EXPECT_EQ(detections.size(), 4u) << angle_deg << " deg, frame " << f;
      }
      for (const auto& d : detections) {
        const TagInBundle* tag = nullptr;
        for (const auto& t : bundle.tags) {
          if (t.id == d.id) tag = &t;
        }
        if (tag == nullptr) {
          ADD_FAILURE() << "unexpected id " << d.id;
          continue;
        }
        const double h = 0.5 * tag->size_m;
        const Eigen::Vector3d in_tag[4] = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
        std::array<Eigen::Vector2d, 4> truth;
        Eigen::Vector2d centre = Eigen::Vector2d::Zero();
        for (std::size_t k = 0; k < 4; ++k) {
          truth[k] = *camera.project(T_world_cam.inverse() *
                                     (bundle.T_world_bundle * (tag->T_bundle_tag * in_tag[k])));
          centre += 0.25 * truth[k];
        }
        for (std::size_t k = 0; k < 4; ++k) {
          sum_sq += (d.corners[k] - truth[k]).squaredNorm();
          sum_outward += (d.corners[k] - truth[k]).dot((truth[k] - centre).normalized());
          ++corners;
        }
      }
    }
  }
  const double n = std::max(1, corners);
  return {std::sqrt(sum_sq / n), sum_outward / n};
}

double lab_corner_rms(const TagDetectorSettings& settings, int frames) {
  return lab_corner_error(settings, frames).rms;
}

// libapriltag's edge refinement steps by whole pixels over +-2 px, coarse on
// 14 px tags: its corners sit 0.22 px RMS from the truth there (0.13 px of it
// a bias outwards). Detected again in a 2x upsampled crop, the steps halve;
// measured 0.10 px at 0 deg and 0.16 px at 40 deg, so at most 0.8 of the
// plain corners leaves room for the noise of 8 frames per angle.
TEST(TagDetector, UpsampledRedetectionBringsSmallTagCornersCloser) {
  TagDetectorSettings plain;
  plain.decimate = 1.0;
  TagDetectorSettings upsampled = plain;
  upsampled.upsample = 2;
  const double rms_plain = lab_corner_rms(plain, 8);
  const double rms_upsampled = lab_corner_rms(upsampled, 8);
  std::printf("corner RMS at 5 m: %.3f px plain, %.3f px upsampled 2x\n", rms_plain, rms_upsampled);
  EXPECT_LT(rms_upsampled, 0.8 * rms_plain);
  // Tags at least upsample_below_px long keep libapriltag's corners exactly.
  upsampled.upsample_below_px = 10.0;
  EXPECT_EQ(lab_corner_rms(upsampled, 2), lab_corner_rms(plain, 2));
}

// The same 14 px tags with every edge fitted again (bilinear reads; the
// gradient's centroid where the black runs two cells deep, the stripe's
// centre where the border is one cell wide): measured over 30 frames at 0 /
// 40 deg, RMS 0.222 / 0.217 -> 0.068 / 0.108 px, outward bias 0.135 / 0.113
// -> -0.011 / -0.031 px. The bounds (0.7x, 0.5x) leave room for 8 frames' noise.
TEST(TagDetector, SubpixelEdgesRemoveTheOutwardBiasOfSmallTags) {
  TagDetectorSettings plain;
  plain.decimate = 1.0;
  TagDetectorSettings subpixel = plain;
  subpixel.subpixel_edges = true;
  const CornerError e_plain = lab_corner_error(plain, 8);
  const CornerError e_subpixel = lab_corner_error(subpixel, 8);
  std::printf("corners at 5 m: RMS %.3f -> %.3f px, outward %+.3f -> %+.3f px\n", e_plain.rms,
              e_subpixel.rms, e_plain.outward, e_subpixel.outward);
  EXPECT_GT(e_plain.outward, 0.08);  // the bias this is for
  EXPECT_LT(e_subpixel.rms, 0.7 * e_plain.rms);
  EXPECT_LT(std::abs(e_subpixel.outward), 0.5 * e_plain.outward);
}

// At 60 deg the 14 px tags' cells are 0.85 px wide across the vertical edges:
// too thin to fit, the corners stay libapriltag's; with upsample on as well,
// such a tag is detected again 2x upsampled and fitted there. Measured over 30
// frames: 0.247 px plain (and subpixel alone), 0.129 px with both; over 8,
// 0.241 and 0.156 px. (At 60 deg libapriltag misses a tag now and then; the
// refinements never drop one, so all three see the same detections.)
TEST(TagDetector, TagsTooThinToFitGoToTheUpsampledCrop) {
  TagDetectorSettings plain;
  plain.decimate = 1.0;
  TagDetectorSettings subpixel = plain;
  subpixel.subpixel_edges = true;
  TagDetectorSettings both = subpixel;
  both.upsample = 2;
  const CornerError e_plain = lab_corner_error(plain, 8, {60.0}, false);
  EXPECT_EQ(lab_corner_error(subpixel, 8, {60.0}, false).rms, e_plain.rms);
  const CornerError e_both = lab_corner_error(both, 8, {60.0}, false);
  std::printf("corners at 5 m, 60 deg: RMS %.3f -> %.3f px\n", e_plain.rms, e_both.rms);
  EXPECT_LT(e_both.rms, 0.8 * e_plain.rms);
}

TEST(TagDetector, SettingsOutOfRangeNameTheKey) {
  const auto error_of = [](const std::string& yaml) {
    try {
      read_tag_detector_settings(ConfigNode::parse(yaml, "atm.yaml")["detector"]);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(error_of("detector: {min_white_black_diff: 300}\n")
                .find("atm.yaml:1: detector.min_white_black_diff: expected 0 to 255"),
            std::string::npos)
      << error_of("detector: {min_white_black_diff: 300}\n");
  EXPECT_NE(error_of("detector: {upsample: 0}\n")
                .find("atm.yaml:1: detector.upsample: expected 1 (off) to 8"),
            std::string::npos)
      << error_of("detector: {upsample: 0}\n");
  EXPECT_NE(
      error_of("detector: {min_white_black: 3}\n").find("did you mean 'min_white_black_diff'"),
      std::string::npos);
}

}  // namespace
}  // namespace fmc
