// Preintegration on real data: the EuRoC V1_02 and V1_01 IMU (ADIS16448, 200 Hz)
// integrated from the ground-truth state with the ground-truth biases
// predicts the ground-truth pose one second later (Eq. 6-8 composed with the
// start state). The errors are the sensor's noise and the ground truth's own
// error, not the integration's: a plain midpoint integration reaches about
// 3 cm and 0.15 deg, so medians under 4 cm and 0.25 deg leave room for the
// noise of a single window and fail for a wrong frame, sign or time base.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "core/so3.hpp"
#include "eval/trajectory_metrics.hpp"
#include "factors/imu_preintegration.hpp"
#include "frontends/euroc_dataset.hpp"

namespace fmc {
namespace {

const std::string kShared = FMC_SHARED_DIR;

using ImuIterator = std::vector<ImuSample>::const_iterator;

// The first sample at or after t.
ImuIterator first_at_or_after(const std::vector<ImuSample>& imu, TimeNs t) {
  return std::lower_bound(imu.begin(), imu.end(), t,
                          [](const ImuSample& s, TimeNs v) { return s.t < v; });
}

// The sample at time t, linear between its neighbours (t strictly inside the data).
ImuSample imu_at(const std::vector<ImuSample>& imu, TimeNs t) {
  const ImuIterator after = first_at_or_after(imu, t);
  return after->t == t ? *after : interpolate(*(after - 1), *after, t);
}

// Windows of 1 s every 2 s over the sequence: the median position and
// rotation errors of the prediction against the ground truth.
void expect_one_second_predictions(const std::string& name, const std::string& imu_path,
                                   const std::string& gt_path) {
  const std::vector<ImuSample> imu = read_euroc_imu(imu_path);
  const std::vector<GroundTruthState> gt = read_euroc_groundtruth(gt_path);
  ASSERT_GT(gt.size(), 1000u);

  ImuNoiseParameters noise;  // ADIS16448 datasheet figures, as the EuRoC sensor.yaml
  noise.gyro_noise_density = 1.6968e-4;
  noise.gyro_random_walk = 1.9393e-5;
  noise.accel_noise_density = 2.0e-3;
  noise.accel_random_walk = 3.0e-3;
  noise.gravity = 9.81;
  const Eigen::Vector3d g(0.0, 0.0, -noise.gravity);
  const TimeNs horizon = 1'000'000'000LL;

  std::vector<double> position_errors, rotation_errors_deg;
  // Windows every 2 s over the whole sequence, each starting at a ground-truth stamp.
  TimeNs next_start = gt.front().t;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    const GroundTruthState& start = gt[i];
    if (start.t < next_start) continue;
    next_start = start.t + 2 * horizon;
    // The ground-truth stamp nearest one second later.
    const auto j = std::lower_bound(gt.begin() + static_cast<long>(i), gt.end(), start.t + horizon,
                                    [](const GroundTruthState& s, TimeNs v) { return s.t < v; });
    if (j == gt.end()) break;
    const GroundTruthState& end = *j;
    if (start.t <= imu.front().t || end.t >= imu.back().t) continue;

    ImuPreintegrator preintegration(noise, start.accel_bias, start.gyro_bias);
    preintegration.add(imu_at(imu, start.t));
    for (auto s = first_at_or_after(imu, start.t + 1); s != imu.end() && s->t < end.t; ++s)
      preintegration.add(*s);
    preintegration.add(imu_at(imu, end.t));
    const double dt = preintegration.dt();
    ASSERT_NEAR(dt, 1e-9 * static_cast<double>(end.t - start.t), 1e-12);

    // Eq. 6-8 composed with the start state (world z up, gravity -z).
    const Eigen::Quaterniond& q0 = start.T_world_body.q;
    const Eigen::Vector3d p1 = start.T_world_body.p + start.v_world * dt + 0.5 * g * dt * dt +
                               q0 * preintegration.delta_p();
    const Eigen::Quaterniond q1 = q0 * preintegration.delta_q();
    position_errors.push_back((p1 - end.T_world_body.p).norm());
    rotation_errors_deg.push_back(log_so3(end.T_world_body.q.conjugate() * q1).norm() * 180.0 /
                                  M_PI);
  }
  ASSERT_GE(position_errors.size(), 20u) << "windows spread across the sequence";
  const ErrorStatistics position = compute_statistics(position_errors);
  const ErrorStatistics rotation_deg = compute_statistics(rotation_errors_deg);
  std::printf("%s: %zu windows of 1 s, median error %.4f m, %.4f deg (max %.4f m, %.4f deg)\n",
              name.c_str(), position.count, position.median, rotation_deg.median, position.max,
              rotation_deg.max);
  EXPECT_LT(position.median, 0.04);
  EXPECT_LT(rotation_deg.median, 0.25);
}

TEST(ImuPreintegration, PredictsTheRealEurocV102GroundTruthOneSecondAhead) {
  const std::string imu_path = kShared + "/data/real/euroc/V102_imu0.csv";
  const std::string gt_path = kShared + "/data/real/evo/V102_groundtruth.csv";
  if (!std::filesystem::exists(imu_path) || !std::filesystem::exists(gt_path))
    GTEST_SKIP() << "real EuRoC files absent (" << imu_path << ", " << gt_path << ")";
  expect_one_second_predictions("V1_02", imu_path, gt_path);
}

// V1_01 whole (145 s of IMU, the vicon2gt ground truth with its biases).
TEST(ImuPreintegration, PredictsTheRealEurocV101GroundTruthOneSecondAhead) {
  const std::string dir = kShared + "/data/real/euroc_v101_micro/mav0";
  const std::string imu_path = dir + "/imu0/data.csv";
  const std::string gt_path = dir + "/state_groundtruth_estimate0/data.csv";
  if (!std::filesystem::exists(imu_path) || !std::filesystem::exists(gt_path))
    GTEST_SKIP() << "real EuRoC files absent (" << imu_path << ", " << gt_path << ")";
  expect_one_second_predictions("V1_01", imu_path, gt_path);
}

}  // namespace
}  // namespace fmc
