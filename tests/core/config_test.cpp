#include "core/config.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "core/calibration.hpp"
#include "core/tag_map.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

using test::error_of;

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = test::temp_path(name);
  std::ofstream(path) << text;
  return path;
}

TEST(Config, MalformedYamlNamesFileLineAndColumn) {
  const std::string path = write_temp("bad.yaml", "fusion:\n  horizon_s: [1, 2\n  x: 3\n");
  const std::string message = error_of([&] { ConfigNode::load_file(path); });
  EXPECT_NE(message.find(path + ":"), std::string::npos) << message;
  EXPECT_NE(message.find("malformed YAML"), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
}

// A map key that is a list or a map (tests/fuzz/fuzz_config found one made
// yaml-cpp throw a bad conversion out of the reader): an error naming the file,
// the line and the map, in a file and in a --set value.
TEST(Config, MapKeysThatAreNotNamesAreErrors) {
  const std::string path = write_temp("list_key.yaml", "svio:\n  window:\n    ? [a, b]\n    : 1\n");
  EXPECT_EQ(error_of([&] { ConfigNode::load_file(path); }),
            path + ":3: svio.window: a map key must be a name, not a list, a map or null");
  const std::string plain = write_temp("plain.yaml", "svio: {window: {keyframes: 10}}\n");
  const std::string message = error_of(
      [&] { ConfigNode::load_file(plain, {ConfigOverride::parse("svio.window={[1]: 2}")}); });
  EXPECT_NE(message.find("a map key must be a name"), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  // An index past any list's length, past what stoul holds too (fuzz_config).
  const std::string list = write_temp("list.yaml", "fusion: {factors: [{type: a}]}\n");
  EXPECT_NE(error_of([&] {
              ConfigNode::load_file(
                  list, {ConfigOverride::parse("fusion.factors[99999999999999999999999].w=1")});
            }).find("no element [99999999999999999999999] (the list has 1)"),
            std::string::npos);
}

TEST(Config, MissingFileIsAnError) {
  EXPECT_NE(error_of([] {
              ConfigNode::load_file("/nonexistent/x.yaml");
            }).find("/nonexistent/x.yaml: cannot open"),
            std::string::npos);
}

TEST(Config, UnknownKeySuggestsTheNearest) {
  const ConfigNode root = ConfigNode::parse("fusion:\n  horizn_s: 3\n", "p.yaml");
  const std::string message = error_of([&] {
    root["fusion"].expect_keys({"horizon_s", "factors"});
  });
  EXPECT_EQ(
      message,
      "p.yaml:2: fusion.horizn_s: unknown key 'horizn_s'; did you mean 'horizon_s'? (valid keys: "
      "horizon_s, factors)");
}

TEST(Config, MissingKeyAndWrongTypeNameThePath) {
  const ConfigNode root = ConfigNode::parse("a:\n  b: {c: high}\n", "p.yaml");
  EXPECT_EQ(error_of([&] { root["a"]["b"].get<double>("c"); }),
            "p.yaml:2: a.b.c: expected a number, got 'high'");
  EXPECT_EQ(error_of([&] { root["a"]["b"].get<double>("d"); }),
            "p.yaml:2: a.b: missing required key 'd'");
  EXPECT_EQ(error_of([&] { root["a"].get<double>("b"); }),
            "p.yaml:2: a.b: expected a number, got a map");
  EXPECT_EQ(error_of([&] { ConfigNode::parse("x: .nan", "n.yaml").get<double>("x"); }),
            "n.yaml:1: x: expected a finite number, got '.nan'");
}

TEST(Config, ListElementsHaveIndexedPaths) {
  const ConfigNode root =
      ConfigNode::parse("factors:\n  - {type: a}\n  - {type: b, w: x}\n", "p.yaml");
  const auto items = root["factors"].elements();
  ASSERT_EQ(items.size(), 2u);
  EXPECT_EQ(error_of([&] { items[1].get<double>("w"); }),
            "p.yaml:3: factors[1].w: expected a number, got 'x'");
}

TEST(Config, NearestKeyDoesNotSuggestFarNames) {
  EXPECT_EQ(nearest_key("weight", {"weigth", "loss"}), "weigth");
  EXPECT_EQ(nearest_key("zzzzzzzz", {"loss", "type"}), "");
}

TEST(Calibration, ReadsTheD455CamchainOfTable3) {
  const CameraChain chain =
      read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
  ASSERT_EQ(chain.cameras.size(), 2u);
  const auto& left = chain.cameras[0];
  const auto& right = chain.cameras[1];
  EXPECT_DOUBLE_EQ(left.intrinsics[0], 421.67055773095);
  EXPECT_DOUBLE_EQ(right.intrinsics[3], 242.72487054559);
  EXPECT_EQ(left.distortion, DistortionModel::kRadtan);
  EXPECT_DOUBLE_EQ(right.distortion_coeffs[3], -1.450676474277e-3);
  EXPECT_EQ(left.width, 848);
  EXPECT_EQ(left.height, 480);
  // cam1 has no T_cam_imu: chained from T_cn_cnm1, a 95 mm baseline.
  const Pose T_right_left = right.T_cam_imu * left.T_cam_imu.inverse();
  EXPECT_NEAR(T_right_left.p.norm(), 0.095, 1e-12);
}

TEST(Calibration, RejectsANonRigidTransformAndUnknownModels) {
  const std::string bad_rotation =
      "cam0:\n  camera_model: pinhole\n  intrinsics: [1, 1, 0, 0]\n  distortion_model: radtan\n"
      "  distortion_coeffs: [0, 0, 0, 0]\n  resolution: [10, 10]\n"
      "  T_cam_imu: [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n";
  EXPECT_NE(error_of([&] {
              read_camchain(ConfigNode::parse(bad_rotation, "c.yaml"));
            }).find("c.yaml:7: cam0.T_cam_imu: expected a rigid transform"),
            std::string::npos);
  std::string fisheye = bad_rotation;
  fisheye.replace(fisheye.find("radtan"), 6, "fov");
  EXPECT_NE(error_of([&] {
              read_camchain(ConfigNode::parse(fisheye, "c.yaml"));
            }).find("unknown distortion model 'fov' (valid: radtan, equidistant, none)"),
            std::string::npos);
}

// Values no real rig has, which used to run to 0 poses or wrong ones: a
// coefficient of 50, a timeshift of 1e308 s, two cameras at one place.
TEST(Calibration, RejectsValuesNoRigHas) {
  const std::string cam0 =
      "cam0:\n  camera_model: pinhole\n  intrinsics: [400, 400, 320, 240]\n  distortion_model: "
      "radtan\n  distortion_coeffs: [0.1, 0, 0, 0]\n  resolution: [640, 480]\n"
      "  T_cam_imu: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n";
  const std::string cam1 =
      "cam1:\n  camera_model: pinhole\n  intrinsics: [400, 400, 320, 240]\n  distortion_model: "
      "radtan\n  distortion_coeffs: [0.1, 0, 0, 0]\n  resolution: [640, 480]\n"
      "  T_cam_imu: [[1, 0, 0, -0.05], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n";
  EXPECT_EQ(read_camchain(ConfigNode::parse(cam0 + cam1, "c.yaml")).cameras.size(), 2u);
  std::string k1 = cam0 + cam1;
  k1.replace(k1.find("[0.1, 0, 0, 0]"), 14, "[50, 0, 0, 0]");
  EXPECT_EQ(error_of([&] { read_camchain(ConfigNode::parse(k1, "c.yaml")); }),
            "c.yaml:5: cam0.distortion_coeffs: a coefficient beyond +-10: check the distortion "
            "model and the values");
  const std::string shift = cam0 + "  timeshift_cam_imu: 1e308\n" + cam1;
  EXPECT_NE(error_of([&] {
              read_camchain(ConfigNode::parse(shift, "c.yaml"));
            }).find("c.yaml:8: cam0.timeshift_cam_imu: must be within +-1 s"),
            std::string::npos);
  std::string same = cam0 + cam1;
  same.replace(same.find("-0.05"), 5, "0");
  EXPECT_NE(error_of([&] {
              read_camchain(ConfigNode::parse(same, "c.yaml"));
            }).find("cam1: sits within 1 mm of cam0"),
            std::string::npos);
}

TEST(Calibration, ReadsKalibrImuYamlFlatOrNested) {
  const ImuCalibration imu =
      read_imu_calibration_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_imu.yaml");
  EXPECT_DOUBLE_EQ(imu.gyroscope_noise_density, 1.82007349e-3);
  EXPECT_DOUBLE_EQ(imu.accelerometer_random_walk, 4.10302365e-4);
  EXPECT_DOUBLE_EQ(imu.update_rate_hz, 200.0);
  const ConfigNode flat = ConfigNode::parse(
      "accelerometer_noise_density: 0.1\naccelerometer_random_walk: 0.01\ngyroscope_noise_density: "
      "0.001\n"
      "gyroscope_random_walk: 0.0001\nupdate_rate: 100\n",
      "imu.yaml");
  EXPECT_DOUBLE_EQ(read_imu_calibration(flat).update_rate_hz, 100.0);
  const ConfigNode missing = ConfigNode::parse("accelerometer_noise_density: 0.1\n", "imu.yaml");
  EXPECT_NE(error_of([&] {
              read_imu_calibration(missing);
            }).find("missing required key 'accelerometer_random_walk'"),
            std::string::npos);
  // An IMU time offset the pipeline would not apply is refused, not ignored.
  const ConfigNode offset = ConfigNode::parse(
      "accelerometer_noise_density: 0.1\naccelerometer_random_walk: 0.01\ngyroscope_noise_density: "
      "0.001\ngyroscope_random_walk: 0.0001\nupdate_rate: 100\ntime_offset: 0.005\n",
      "imu.yaml");
  EXPECT_NE(error_of([&] {
              read_imu_calibration(offset);
            }).find("imu.yaml:6: time_offset: a non-zero IMU time offset is not applied"),
            std::string::npos);
}

// A key given twice in one map (YAML keeps both, a lookup finds the first)
// is an error naming the file, the line of the second and the key's path.
TEST(Config, AKeyGivenTwiceIsAnError) {
  EXPECT_EQ(error_of([] { ConfigNode::parse("a: 1\nb: {c: 1, d: 2}\na: 2\n", "dup.yaml"); }),
            "dup.yaml:3: a: key given twice in the same map");
  EXPECT_EQ(error_of([] {
              ConfigNode::parse("svio:\n  factors:\n    - {type: x, loss: 1, loss: 2}\n", "d.yaml");
            }),
            "d.yaml:3: svio.factors[0].loss: key given twice in the same map");
}

TEST(TagMap, ReadsTheBridgeMap) {
  const TagMap map =
      read_tag_map_file(std::string(FMC_SOURCE_DIR) + "/configs/maps/bridge_sim.yaml");
  EXPECT_EQ(map.family, "tag36h11");
  ASSERT_EQ(map.bundles.size(), 5u);
  for (const auto& bundle : map.bundles) {
    ASSERT_EQ(bundle.tags.size(), 4u);
    for (const auto& tag : bundle.tags) EXPECT_DOUBLE_EQ(tag.size_m, 0.16);
    // 160 mm tags with 40 mm gaps: centres 200 mm apart.
    EXPECT_NEAR((bundle.tags[0].T_bundle_tag.p - bundle.tags[1].T_bundle_tag.p).norm(), 0.2, 1e-12);
  }
  std::size_t b = 0, t = 0;
  ASSERT_TRUE(map.find(5, &b, &t));
  EXPECT_EQ(b, 1u);
  EXPECT_EQ(t, 1u);
  EXPECT_FALSE(map.find(999, &b, &t));
}

TEST(TagMap, OnlyTag36h11IsRead) {
  const std::string map =
      "tag_family: tag25h9\ntag_bundles:\n  - name: a\n    world_pose: {x: 0, y: 0, z: 0, qw: 1, "
      "qx: 0, qy: 0, qz: 0}\n    layout:\n      - {id: 1, size: 0.16, x: 0, y: 0, z: 0, qw: 1, qx: "
      "0, qy: 0, qz: 0}\n";
  EXPECT_EQ(error_of([&] { read_tag_map(ConfigNode::parse(map, "m.yaml")); }),
            "m.yaml:1: tag_family: 'tag25h9' is not supported (only tag36h11)");
}

TEST(TagMap, RejectsDuplicateIdsAndBadQuaternions) {
  const std::string dup =
      "tag_bundles:\n  - name: a\n    world_pose: {x: 0, y: 0, z: 0, qw: 1, qx: 0, qy: 0, qz: 0}\n "
      "   layout:\n"
      "      - {id: 1, size: 0.16, x: 0, y: 0, z: 0, qw: 1, qx: 0, qy: 0, qz: 0}\n"
      "      - {id: 1, size: 0.16, x: 0.2, y: 0, z: 0, qw: 1, qx: 0, qy: 0, qz: 0}\n";
  EXPECT_EQ(error_of([&] { read_tag_map(ConfigNode::parse(dup, "m.yaml")); }),
            "m.yaml:6: tag_bundles[0].layout[1].id: tag id 1 appears twice in the map");
  std::string bad_q = dup;
  bad_q.replace(bad_q.find("qw: 1, qx: 0, qy: 0, qz: 0}\n    layout"), 5, "qw: 2");
  EXPECT_NE(error_of([&] {
              read_tag_map(ConfigNode::parse(bad_q, "m.yaml"));
            }).find("must have unit norm"),
            std::string::npos);
  // A size the planar pose solver cannot take (1e-9 m crashed it), or none.
  for (const std::string size : {"1e-9", "0", "-0.16", "1e308"}) {
    std::string bad_size = dup;
    bad_size.replace(bad_size.find("size: 0.16"), 10, "size: " + size);
    EXPECT_EQ(error_of([&] { read_tag_map(ConfigNode::parse(bad_size, "m.yaml")); }),
              "m.yaml:5: tag_bundles[0].layout[0].size: tag size must be between 0.001 and 100 "
              "(metres)")
        << size;
  }
}

TEST(Config, VerboseEchoesEachValueOnce) {
  set_config_echo(true);
  ::testing::internal::CaptureStderr();
  const ConfigNode root = ConfigNode::parse("a: 1.5\n", "echo.yaml");
  root.get<double>("a");
  root.get<double>("a");
  const std::string echoed = ::testing::internal::GetCapturedStderr();
  set_config_echo(false);
  EXPECT_EQ(echoed, "[config] echo.yaml: a = 1.5\n");
}

TEST(Config, ValuesReadIncludingDefaultsRebuildTheFileLayout) {
  const ConfigNode root = ConfigNode::parse(
      "svio:\n  window: {keyframes: 7}\n  factors:\n    - {type: a}\n    - {type: b, weight: 2.5}\n"
      "unused: 3\n",
      "resolved_test.yaml");
  EXPECT_EQ(root["svio"]["window"].get<int>("keyframes"), 7);
  EXPECT_DOUBLE_EQ(root["svio"]["window"].get_or("pixel_sigma", 1.25), 1.25);  // a default
  const auto factors = root["svio"]["factors"].elements();
  EXPECT_EQ(factors[1].get<std::string>("type"), "b");
  EXPECT_DOUBLE_EQ(factors[1].get_or("weight", 1.0), 2.5);
  EXPECT_EQ(factors[0].get<std::string>("type"), "a");

  const YAML::Node used = config_values_read("resolved_test.yaml");
  EXPECT_EQ(used["svio"]["window"]["keyframes"].as<int>(), 7);
  EXPECT_DOUBLE_EQ(used["svio"]["window"]["pixel_sigma"].as<double>(), 1.25);
  ASSERT_TRUE(used["svio"]["factors"].IsSequence());
  ASSERT_EQ(used["svio"]["factors"].size(), 2u);
  EXPECT_EQ(used["svio"]["factors"][0]["type"].as<std::string>(), "a");
  EXPECT_DOUBLE_EQ(used["svio"]["factors"][1]["weight"].as<double>(), 2.5);
  EXPECT_FALSE(used["unused"]);  // never read, so not "used"
  EXPECT_EQ(config_values_read("never_loaded.yaml").size(), 0u);
}

TEST(Config, ExtendsLaysAFileOverItsBase) {
  const std::string base =
      write_temp("base_cfg.yaml", "a: {x: 1, y: 2}\nlist: [1, 2, 3]\noff: {z: 1}\n");
  const std::string base_name = base.substr(base.rfind('/') + 1);  // beside the child
  const std::string child =
      write_temp("child_cfg.yaml", "extends: " + base_name + "\na: {y: 5}\nlist: [9]\noff: null\n");
  const ConfigNode root = ConfigNode::load_file(child);
  EXPECT_EQ(root["a"].get<int>("x"), 1);          // from the base
  EXPECT_EQ(root["a"].get<int>("y"), 5);          // overridden
  EXPECT_EQ(root["list"].elements().size(), 1u);  // lists replace
  EXPECT_FALSE(root.has("off"));                  // null switches a section off
  EXPECT_FALSE(root.has("extends"));
  EXPECT_EQ(root.file(), child);

  const std::string missing = write_temp("orphan_cfg.yaml", "extends: nowhere.yaml\n");
  const std::string message = error_of([&] { ConfigNode::load_file(missing); });
  EXPECT_NE(message.find("orphan_cfg.yaml"), std::string::npos) << message;
  EXPECT_NE(message.find("extends"), std::string::npos) << message;
  const std::string loop_path = test::temp_path("loop_cfg.yaml");
  const std::string loop =
      write_temp("loop_cfg.yaml", "extends: " + loop_path.substr(loop_path.rfind('/') + 1) + "\n");
  EXPECT_NE(error_of([&] { ConfigNode::load_file(loop); }).find("deeper than 8"),
            std::string::npos);
}

TEST(Config, ErrorsNameTheFileAndLineEachValueCameFrom) {
  // Through `extends:` and `--set` the config is one merged tree; an error must
  // still point at the file and line the user has to edit.
  const std::string base = write_temp(
      "origin_base.yaml",
      "svio:\n  window:\n    keyframes: 10\n    outlier_px: 1.5\n  bogus_key: 3\nlist: [1, 2]\n");
  const std::string base_name = base.substr(base.rfind('/') + 1);
  const std::string child =
      write_temp("origin_child.yaml", "extends: " + base_name +
                                          "\n# the window\nsvio:\n  window:\n    keyframes: ten\n"
                                          "list:\n  - 7\n  - x\n");
  const ConfigNode root = ConfigNode::load_file(child);
  const std::string in_child = error_of([&] { root["svio"]["window"].get<int>("keyframes"); });
  EXPECT_NE(in_child.find(child + ":5: svio.window.keyframes: expected an integer"),
            std::string::npos)
      << in_child;
  EXPECT_EQ(root["svio"]["window"]["outlier_px"].location(), base + ":4: svio.window.outlier_px");
  const std::string unknown = error_of([&] { root["svio"].expect_keys({"window"}); });
  EXPECT_NE(unknown.find(base + ":5: svio.bogus_key: unknown key"), std::string::npos) << unknown;
  const std::string element = error_of([&] { root["list"].elements()[1].as<int>(); });
  EXPECT_NE(element.find(child + ":8: list[1]"), std::string::npos) << element;
  EXPECT_EQ(root.location(), child + ": (top level)");

  const ConfigNode overridden =
      ConfigNode::load_file(child, {ConfigOverride::parse("svio.window.outlier_px=abc")});
  const std::string from_set =
      error_of([&] { overridden["svio"]["window"].get<double>("outlier_px"); });
  EXPECT_NE(from_set.find("--set svio.window.outlier_px=abc: svio.window.outlier_px: expected a "
                          "number"),
            std::string::npos)
      << from_set;
  EXPECT_EQ(overridden["svio"]["window"]["keyframes"].location(),
            child + ":5: svio.window.keyframes");
}

TEST(Config, OverridesReplaceValuesSelectedByPathTypeOrIndex) {
  const std::string file = write_temp(
      "override_cfg.yaml",
      "fusion:\n  factors:\n    - {type: relative_pose, weight: {policy: fixed, value: 0.1}}\n"
      "    - {type: absolute_pose, weight: {policy: fixed, value: 0.9}}\n"
      "svio:\n  window: {keyframes: 10}\n  factors:\n    - {type: reproj, camera: left}\n"
      "    - {type: reproj, camera: right}\natm: {estimator: joint}\nseed: 1\n");
  const auto parse = [](const std::vector<std::string>& texts) {
    std::vector<ConfigOverride> out;
    for (const auto& t : texts) out.push_back(ConfigOverride::parse(t));
    return out;
  };
  const ConfigNode root = ConfigNode::load_file(
      file, parse({"fusion.factors[absolute_pose].weight.value=0.5", "svio.window.keyframes = 15",
                   "svio.factors[camera=right].loss={type: huber, scale: 2}",
                   "fusion.factors[0].weight={policy: covariance}", "atm=null", "seed=7",
                   "new.section.key=[1, 2]"}));
  const auto factors = root["fusion"]["factors"].elements();
  EXPECT_DOUBLE_EQ(factors[1]["weight"].get<double>("value"), 0.5);
  EXPECT_EQ(factors[0]["weight"].get<std::string>("policy"), "covariance");
  EXPECT_FALSE(factors[0]["weight"].has("value"));  // the whole map replaced
  EXPECT_EQ(root["svio"]["window"].get<int>("keyframes"), 15);
  EXPECT_DOUBLE_EQ(root["svio"]["factors"].elements()[1]["loss"].get<double>("scale"), 2.0);
  EXPECT_FALSE(root["svio"]["factors"].elements()[0].has("loss"));
  EXPECT_FALSE(root.has("atm"));  // null switches a section off, as in extends
  EXPECT_EQ(root.get<int>("seed"), 7);
  EXPECT_EQ(root["new"]["section"]["key"].as_numbers().size(), 2u);

  // The file on disk is untouched.
  EXPECT_EQ(ConfigNode::load_file(file).get<int>("seed"), 1);

  const auto error_for = [&](const std::string& text) {
    return error_of([&] { ConfigNode::load_file(file, parse({text})); });
  };
  const std::string ambiguous = error_for("svio.factors[reproj].camera=x");
  EXPECT_NE(ambiguous.find("2 elements have type 'reproj'"), std::string::npos) << ambiguous;
  EXPECT_NE(ambiguous.find("override_cfg.yaml"), std::string::npos) << ambiguous;
  const std::string missing = error_for("fusion.factors[imu].weight=1");
  EXPECT_NE(missing.find("no element with type 'imu'"), std::string::npos) << missing;
  EXPECT_NE(error_for("fusion.factors[5].weight=1").find("the list has 2"), std::string::npos);
  EXPECT_NE(error_for("seed.x=1").find("not a map"), std::string::npos);
  EXPECT_NE(error_for("seed=[1, 2").find("malformed YAML"), std::string::npos);
  EXPECT_NE(error_of([] { ConfigOverride::parse("no_equals_sign"); }).find("KEY=VALUE"),
            std::string::npos);
  EXPECT_EQ(ConfigOverride::parse("a[k=v].b=c=d").value, "c=d");  // first '=' outside [..]
  EXPECT_EQ(error_of([] { ConfigOverride::parse("svio.window.keyframes= "); }),
            "--set 'svio.window.keyframes= ': no value after '=' (KEY=VALUE; null for an empty "
            "value)");
}

}  // namespace
}  // namespace fmc
