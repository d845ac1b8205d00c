#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "apps/lab_experiment.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

// A station whose every frame the stereo gate rejected has no error: the CSV
// must not say 0 (a perfect result) there, and must read back as it was.
TEST(LabResults, AStationWithoutFramesHasNoErrorRatherThanZero) {
  LabResult measured;
  measured.estimator = AtmCase::kJoint;
  measured.distance_m = 5;
  measured.angle_deg = 30;
  measured.err_x_m = 0.0123;
  measured.err_y_m = 0.0045;
  measured.std_x_m = 0.002;
  measured.std_y_m = 0.001;
  measured.ae_mean_m = 0.0091;
  measured.frames_used = 290;
  measured.frames = 300;
  LabResult rejected;
  rejected.estimator = AtmCase::kBundleStereo;
  rejected.distance_m = 5;
  rejected.angle_deg = 0;
  rejected.frames = 300;  // frames_used 0, errors left unset

  const std::string path = test::temp_path("lab_results.csv");
  write_lab_results_csv(path, {measured, rejected});
  std::ifstream in(path);
  std::string header, first, second;
  std::getline(in, header);
  std::getline(in, first);
  std::getline(in, second);
  EXPECT_EQ(second, "bundle_stereo,5,0,,,,,,0,300");

  const auto back = read_lab_results_csv(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_NEAR(back[0].err_x_m, measured.err_x_m, 1e-9);
  EXPECT_NEAR(back[0].ae_mean_m, measured.ae_mean_m, 1e-9);
  EXPECT_EQ(back[0].frames_used, 290);
  EXPECT_TRUE(std::isnan(back[1].err_x_m) && std::isnan(back[1].ae_mean_m));
  EXPECT_EQ(back[1].frames_used, 0);

  // An empty error where frames were used is a bad line, named.
  std::ofstream(path) << header << "\nbundle_stereo,5,0,,0.01,0.01,0.01,0.01,12,300\n";
  const std::string message = test::error_of([&] { read_lab_results_csv(path); });
  EXPECT_NE(message.find(path + ":2: expected a number for err_x_m"), std::string::npos) << message;
}

}  // namespace
}  // namespace fmc
