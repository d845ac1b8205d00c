// Predicted tag detection (graph/tags/tag_search.hpp): the regions hold the tags a
// camera sees and grow with the pose's uncertainty as the projection says,
// detection in them finds what the whole image gives, tags that cannot be
// detected are not searched, and the planner searches in full where the
// prediction is unsure.
#include "graph/tags/tag_search.hpp"

#include <gtest/gtest.h>

#include <string>

#include "core/error.hpp"
#include "frontends/tag_detector.hpp"
#include "sim/bridge_renderer.hpp"

namespace fmc {
namespace {

class TagSearchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    chain_ =
        read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
    world_ = make_bridge_world(BridgeWorldConfig{});
  }
  // A camera `distance` in front of bundle 1, looking at it, turned by `yaw`
  // about the bundle's y axis and shifted `side` metres along its x axis.
  Pose camera_facing_bundle(double distance, double yaw = 0.0, double side = 0.0) const {
    const TagBundle& bundle = world_.true_tags.bundles[1];
    const Eigen::Matrix3d R_wb = bundle.T_world_bundle.q.toRotationMatrix();
    const Eigen::Vector3d towards = Eigen::AngleAxisd(yaw, R_wb.col(1)) * R_wb.col(2);
    const Eigen::Vector3d z = -towards, x = (-R_wb.col(1)).cross(z).normalized();
    Eigen::Matrix3d R;
    R << x, z.cross(x), z;
    return Pose(bundle.T_world_bundle.p + distance * towards + side * R_wb.col(0),
                Eigen::Quaterniond(R));
  }
  // The pixels of every corner of the map's tags in view of T_world_cam.
  std::vector<Eigen::Vector2d> tag_corners(const CameraModel& camera, const Pose& T_world_cam,
                                           std::size_t bundle_index) const {
    const TagBundle& bundle = world_.true_tags.bundles[bundle_index];
    std::vector<Eigen::Vector2d> out;
    for (const TagInBundle& tag : bundle.tags) {
      const double h = 0.5 * tag.size_m;
      for (const Eigen::Vector3d& c : {Eigen::Vector3d(-h, -h, 0), Eigen::Vector3d(h, -h, 0),
                                       Eigen::Vector3d(h, h, 0), Eigen::Vector3d(-h, h, 0)}) {
        out.push_back(*camera.project(T_world_cam.inverse() *
                                      (bundle.T_world_bundle * (tag.T_bundle_tag * c))));
      }
    }
    return out;
  }
  static bool inside(const std::vector<cv::Rect>& regions, const Eigen::Vector2d& p) {
    for (const cv::Rect& r : regions) {
      if (p.x() >= r.x && p.y() >= r.y && p.x() <= r.x + r.width - 1 && p.y() <= r.y + r.height - 1)
        return true;
    }
    return false;
  }
  CameraChain chain_;
  BridgeWorld world_;
};

TEST_F(TagSearchTest, RegionsHoldTheTagsInViewAndLittleElse) {
  const CameraModel camera(chain_.cameras[0]);
  const TagSearchSettings settings;
  for (const double yaw : {0.0, 0.6}) {
    for (const double side : {0.0, 1.2}) {
      const Pose T_world_cam = camera_facing_bundle(3.0, yaw, side);
      const auto regions = predicted_tag_regions(world_.true_tags, TagSearchCamera(camera),
                                                 T_world_cam, 0.0, 0.0, settings);
      ASSERT_FALSE(regions.empty()) << yaw << " " << side;
      int area = 0;
      for (const cv::Rect& r : regions) area += r.area();
      // Four 16 cm tags at 3 m (22 px each, 48 px with quiet zone and margin).
      EXPECT_LT(area, 0.05 * camera.width() * camera.height()) << yaw << " " << side;
      for (const Eigen::Vector2d& c : tag_corners(camera, T_world_cam, 1))
        EXPECT_TRUE(inside(regions, c)) << yaw << " " << side << ": " << c.transpose();
    }
  }
}

TEST_F(TagSearchTest, RegionsGrowWithThePoseUncertaintyAsTheProjectionSays) {
  const CameraModel camera(chain_.cameras[0]);
  TagSearchSettings settings;
  settings.margin_px = 0.0;
  const Pose T_world_cam = camera_facing_bundle(4.0);
  const auto width = [&](double position_sigma, double rotation_sigma) {
    const auto regions =
        predicted_tag_regions(world_.true_tags, TagSearchCamera(camera), T_world_cam,
                              position_sigma, rotation_sigma, settings);
    EXPECT_EQ(regions.size(), 4u);
    return regions.empty() ? 0 : regions[0].width;
  };
  // Each side grows by 3 sigma of the view angle: 3 (s / z + r) f, z the
  // tag's nearest corner depth (4 m facing it); the distortion of this lens
  // and rounding to whole pixels leave 2 px.
  const double f = camera.focal_x();
  EXPECT_NEAR(width(0.1, 0.0) - width(0.0, 0.0), 2 * 3 * (0.1 / 4.0) * f, 2.0);
  EXPECT_NEAR(width(0.0, 0.02) - width(0.0, 0.0), 2 * 3 * 0.02 * f, 2.0);
}

TEST_F(TagSearchTest, DetectionInTheRegionsFindsWhatTheWholeImageGives) {
  const CameraModel camera(chain_.cameras[0]);
  RenderSettings render;
  render.noise = false;
  const BridgeRenderer renderer(world_, render);
  // libapriltag alone and with the pipelines' subpixel edge fit: its quad fit
  // depends on the pixels' coordinates (a crop 16 px in from each side moved
  // corners by 0.07-0.16 px), so the regions are searched in place.
  for (const bool subpixel_edges : {false, true}) {
    TagDetectorSettings detector_settings;
    detector_settings.subpixel_edges = subpixel_edges;
    const TagDetector detector{detector_settings};
    for (const double yaw : {0.0, 0.6}) {
      const Pose T_world_cam = camera_facing_bundle(2.5, yaw, 0.8);
      const cv::Mat image = renderer.render(camera, T_world_cam, 0.0, 1);
      const auto full = detector.detect(image);
      ASSERT_EQ(full.size(), 4u);
      const auto regions = predicted_tag_regions(world_.true_tags, TagSearchCamera(camera),
                                                 T_world_cam, 0.05, 0.005, TagSearchSettings{});
      const auto found = detector.detect(image, regions);
      ASSERT_EQ(found.size(), full.size());
      for (const TagDetection& a : full) {
        const TagDetection* b = nullptr;
        for (const TagDetection& c : found) b = c.id == a.id ? &c : b;
        ASSERT_NE(b, nullptr) << a.id;
        for (std::size_t k = 0; k < 4; ++k)  // the same arithmetic on the same pixels
          EXPECT_EQ(a.corners[k], b->corners[k]) << a.id << " corner " << k;
        EXPECT_EQ(a.decision_margin, b->decision_margin) << a.id;
      }
      // A region away from the tags finds none; no region, nothing.
      EXPECT_TRUE(detector.detect(image, {cv::Rect(0, 0, 64, 64)}).empty());
      EXPECT_TRUE(detector.detect(image, std::vector<cv::Rect>{}).empty());
    }
  }
}

TEST_F(TagSearchTest, TagsThatCannotBeDetectedAreNotSearched) {
  const CameraModel camera(chain_.cameras[0]);
  const TagSearchSettings settings;
  const auto regions = [&](const Pose& T_world_cam, std::size_t bundle) {
    TagMap one = world_.true_tags;
    one.bundles = {world_.true_tags.bundles[bundle]};
    return predicted_tag_regions(one, TagSearchCamera(camera), T_world_cam, 0.0, 0.0, settings);
  };
  ASSERT_EQ(regions(camera_facing_bundle(3.0), 1).size(), 4u);
  // From behind: the camera the far side of the tags' plane, looking at them.
  const Pose behind = camera_facing_bundle(-3.0) *
                      Pose(Eigen::Vector3d::Zero(),
                           Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY())));
  EXPECT_TRUE(regions(behind, 1).empty());
  // At 85 deg from their normal.
  EXPECT_TRUE(regions(camera_facing_bundle(3.0, 85.0 * M_PI / 180.0), 1).empty());
  // Too far: 16 cm at 14 m is 4.8 px across (min_tag_px 6).
  EXPECT_TRUE(regions(camera_facing_bundle(14.0), 1).empty());
  // Looking away.
  EXPECT_TRUE(regions(camera_facing_bundle(3.0) *
                          Pose(Eigen::Vector3d::Zero(), Eigen::Quaterniond(Eigen::AngleAxisd(
                                                            M_PI, Eigen::Vector3d::UnitY()))),
                      1)
                  .empty());
  // A tag reaching behind the camera (seen 0.1 m off its face, looking
  // along its x axis) may cover any part of the image.
  const TagBundle& bundle = world_.true_tags.bundles[1];
  const Pose T_world_tag = bundle.T_world_bundle * bundle.tags[0].T_bundle_tag;
  Eigen::Matrix3d R;  // camera z along the tag's x, camera y along the tag's -z
  R << Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX();
  R.col(0) = R.col(1).cross(R.col(2));
  const Pose T_world_cam = T_world_tag * Pose(Eigen::Vector3d(0, 0, 0.1), Eigen::Quaterniond(R));
  const auto all = regions(T_world_cam, 1);
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0], cv::Rect(0, 0, camera.width(), camera.height()));
}

TEST_F(TagSearchTest, ThePlannerSearchesInFullWhereThePredictionIsUnsure) {
  TagSearchSettings settings;
  settings.predicted = true;
  settings.full_frame_every = 5;
  TagSearchPlanner planner(settings, chain_, world_.true_tags);
  const double dt = 1.0 / 30;
  EXPECT_TRUE(planner.next(dt).full_frame);  // no world pose yet
  const Pose T_imu_cam = chain_.cameras[0].T_cam_imu.inverse();
  const Pose T_world_body = camera_facing_bundle(3.0) * T_imu_cam.inverse();
  planner.observe_pose(T_world_body, 0.5);
  EXPECT_TRUE(planner.next(dt).full_frame);  // a pose, but no fix placed it
  planner.on_fix();
  int full = 0;
  for (int i = 0; i < 10; ++i) {
    const TagSearch s = planner.next(dt);
    full += s.full_frame;
    if (!s.full_frame) {
      EXPECT_FALSE(s.regions[0].empty());
    }
  }
  EXPECT_EQ(full, 2);  // every 5th frame
  planner.on_restart();
  EXPECT_TRUE(planner.next(dt).full_frame);
  EXPECT_TRUE(planner.next(dt).full_frame);
  planner.on_fix();
  EXPECT_FALSE(planner.next(dt).full_frame);
  // Looking away from every tag: nothing to search.
  planner.observe_pose(
      T_world_body * Pose(Eigen::Vector3d::Zero(),
                          Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()))),
      0.5);
  EXPECT_TRUE(planner.next(dt).empty());
  // 250 m flown since the fix: 0.1 + 0.02 x 250 = 5.1 m, past max_position_sigma_m.
  Pose far = T_world_body;
  far.p.x() += 250.0;
  planner.observe_pose(far, 0.5);
  EXPECT_TRUE(planner.next(dt).full_frame);
  EXPECT_GT(planner.full_frames(), 0);
  EXPECT_GT(planner.region_frames(), 0);
  EXPECT_EQ(planner.skipped_frames(), 1);
  // The reference: every frame in full.
  settings.predicted = false;
  TagSearchPlanner reference(settings, chain_, world_.true_tags);
  reference.observe_pose(T_world_body, 0.5);
  reference.on_fix();
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(reference.next(dt).full_frame);
}

// With the IMU's motion since the last world pose, the regions are where the
// propagated pose puts the tags, and only the gap the IMU has not reached
// grows them: turning 0.2 rad in a frame period, the tags stay inside and the
// regions are smaller than the ones grown by max_rate_rad_s over the period.
TEST_F(TagSearchTest, TheImuCarriesThePredictionToTheFrame) {
  const TagSearchSettings settings;
  TagSearchPlanner planner(settings, chain_, world_.true_tags);
  const Pose T_imu_cam = chain_.cameras[0].T_cam_imu.inverse();
  const Pose T_world_body_then = camera_facing_bundle(3.0) * T_imu_cam.inverse();
  const Pose T_world_body_now = camera_facing_bundle(3.0, 0.2) * T_imu_cam.inverse();
  planner.observe_pose(T_world_body_then, 0.5);
  planner.on_fix();
  const double dt = 1.0 / 30;
  const TagSearch carried = planner.next(dt, T_world_body_then.inverse() * T_world_body_now, 0.0);
  const TagSearch held = planner.next(dt);
  ASSERT_FALSE(carried.full_frame);
  ASSERT_FALSE(held.full_frame);
  const CameraModel camera(chain_.cameras[0]);
  const auto expected =
      predicted_tag_regions(world_.true_tags, TagSearchCamera(camera), T_world_body_now * T_imu_cam,
                            settings.fix_sigma_m, settings.fix_sigma_rad, settings);
  EXPECT_EQ(carried.regions[0], expected);
  for (const Eigen::Vector2d& c : tag_corners(camera, T_world_body_now * T_imu_cam, 1))
    EXPECT_TRUE(inside(carried.regions[0], c)) << c.transpose();
  const auto area = [](const std::vector<cv::Rect>& regions) {
    int sum = 0;
    for (const cv::Rect& r : regions) sum += r.area();
    return sum;
  };
  // Grown by 3 (0.01 + 1.5 / 30) rad against 3 x 0.01 rad: several times the area.
  EXPECT_LT(2 * area(carried.regions[0]), area(held.regions[0]));
}

TEST(TagSearchSettings, BadValuesNameTheKey) {
  const auto error_of = [](const std::string& yaml) {
    try {
      read_tag_search_settings(ConfigNode::parse(yaml, "atm.yaml")["search"]);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(error_of("search: {full_frame_every: 0}\n")
                .find("atm.yaml:1: search.full_frame_every: must be at least 1"),
            std::string::npos)
      << error_of("search: {full_frame_every: 0}\n");
  EXPECT_NE(error_of("search: {drift_per_m: -1}\n").find("search.drift_per_m: must be zero"),
            std::string::npos);
  EXPECT_NE(error_of("search: {predict: true}\n").find("did you mean 'predicted'"),
            std::string::npos)
      << error_of("search: {predict: true}\n");
  const TagSearchSettings s = read_tag_search_settings(
      ConfigNode::parse("search: {predicted: false, margin_px: 8}\n", "atm.yaml")["search"]);
  EXPECT_FALSE(s.predicted);
  EXPECT_EQ(s.margin_px, 8.0);
}

}  // namespace
}  // namespace fmc
