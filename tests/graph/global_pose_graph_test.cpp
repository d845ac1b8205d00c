#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/so3.hpp"
#include "eval/trajectory_metrics.hpp"
#include "graph/fusion/stream_fusion.hpp"
#include "sim/drift_flight.hpp"

namespace fmc {
namespace {

const char* const kPaperFusion = R"(
fusion:
  horizon_s: 120
  solver: {max_iterations: 10}
  factors:
    - {type: relative_pose, source: svio, weight: {policy: fixed, value: 0.1}}
    - {type: absolute_pose, source: atm, weight: {policy: fixed, value: 0.9}, loss: {type: huber, scale: 1.0}}
)";

ConfigNode fusion_config(const std::string& yaml) {
  return ConfigNode::parse(yaml, "fusion.yaml")["fusion"];
}

// About 120 m of zigzag flight along a bridge, piers every 25 m.
DriftFlightConfig bridge_flight(unsigned long long seed) {
  DriftFlightConfig c;
  c.pattern.longitudinal_m = 100.0;
  c.pattern.lateral_m = 2.0;
  c.pattern.leg_m = 8.0;
  c.pattern.return_home = false;
  c.seed = seed;
  c.bundle_positions = {
      {-1.0, 0.0, 0.5}, {22.0, 0.0, 4.0}, {47.0, 0.0, 4.0}, {72.0, 0.0, 4.0}, {97.0, 0.0, 4.0}};
  c.fix_range_m = 3.0;
  c.max_fixes_per_pass = 10;
  return c;
}

LoggedStreams streams_of(const DriftFlight& flight, bool with_covariance) {
  LoggedStreams s;
  s.odometry = flight.odometry;
  s.fixes = flight.fixes;
  if (with_covariance) {
    s.odometry_covariance = CovarianceTable();
    s.fix_covariance = CovarianceTable();
    for (std::size_t i = 0; i < flight.odometry.size(); ++i) {
      (*s.odometry_covariance)[flight.odometry[i].t] = flight.odometry_covariance[i];
    }
    for (std::size_t i = 0; i < flight.fixes.size(); ++i)
      (*s.fix_covariance)[flight.fixes[i].t] = flight.fix_covariance[i];
  }
  return s;
}

double path_length(const Trajectory& t) {
  double length = 0.0;
  for (std::size_t i = 1; i < t.size(); ++i) length += (t[i].pose.p - t[i - 1].pose.p).norm();
  return length;
}

TEST(GlobalPoseGraph, FusedErrorIsAtMostAThirdOfTheOdometrys) {
  const auto registries = make_registries();
  for (const unsigned long long seed : {1ull, 2ull, 3ull}) {
    const DriftFlight flight = simulate_drift_flight(bridge_flight(seed));
    GlobalPoseGraph graph(fusion_config(kPaperFusion), *registries);
    fuse_streams(graph, streams_of(flight, false));
    EvaluationOptions none;
    EvaluationOptions origin;
    origin.alignment = Alignment::kOrigin;
    const double odom = evaluate(flight.ground_truth, flight.odometry, origin).ape.rmse;
    const double fused = evaluate(flight.ground_truth, graph.trajectory(), none).ape.rmse;
    const double online = evaluate(flight.ground_truth, graph.online_trajectory(), none).ape.rmse;
    std::printf(
        "seed %llu: %.0f m path, %zu fixes; APE RMSE odometry %.3f m, fused smoothed %.3f m (ratio "
        "%.3f), "
        "online %.3f m (ratio %.3f)\n",
        seed, path_length(flight.ground_truth), flight.fixes.size(), odom, fused, fused / odom,
        online, online / odom);
    EXPECT_GT(path_length(flight.ground_truth), 110.0);
    EXPECT_GT(odom, 0.5) << "the odometry must drift for the test to mean anything";
    EXPECT_LE(fused, odom / 3.0) << "seed " << seed;
    EXPECT_LE(online, odom / 3.0) << "seed " << seed;
  }
}

// The paper's fusion with `lines` (each "  key: value\n") added to its map.
std::string paper_fusion_with(const std::string& lines) {
  std::string yaml = kPaperFusion;
  yaml.insert(yaml.find("  factors:"), lines);
  return yaml;
}

// The drift between two passes by tags is the odometry chain's slowest mode:
// for N nodes of weight w its Hessian eigenvalue is ~ w (pi / N)^2 (1e-7 for
// two minutes of 30 Hz odometry), far below Levenberg-Marquardt's first
// damping when the trust region starts at Ceres' 1e4 (1e-4 of the diagonal).
// Started near Gauss-Newton (1e8) the solves converge in a few steps; at 1e4
// a pass's first fix often needs more than max_iterations.
TEST(GlobalPoseGraph, SolvesConvergeWhenTheTrustRegionStartsWide) {
  const auto registries = make_registries();
  // The fusion benchmark's flight, 120 m of it: bundles 40 m apart, fixes at
  // 2 Hz, ~80 s of zigzag drift before each pass's first fix.
  DriftFlightConfig c;
  c.pattern.longitudinal_m = 120.0;
  c.pattern.leg_m = 8.0;
  c.pattern.lateral_m = 8.0;
  c.fix_rate_hz = 2.0;
  c.max_fixes_per_pass = 10;
  c.fix_range_m = 3.0;
  for (int i = 0; i < 4; ++i) c.bundle_positions.emplace_back(-3.0 + 40.0 * i, 0.0, 4.0);
  const DriftFlight flight = simulate_drift_flight(c);
  EvaluationOptions origin;
  origin.alignment = Alignment::kOrigin;
  const double odometry = evaluate(flight.ground_truth, flight.odometry, origin).ape.rmse;
  const auto fuse_with_radius = [&](const std::string& radius) {
    std::string yaml = kPaperFusion;
    const std::string from = "solver: {max_iterations: 10}";
    yaml.replace(yaml.find(from), from.size(),
                 "solver: {max_iterations: 10, function_tolerance: 1.0e-6, parameter_tolerance: "
                 "1.0e-6, initial_trust_region_radius: " +
                     radius + "}");
    GlobalPoseGraph graph(fusion_config(yaml), *registries);
    fuse_streams(graph, streams_of(flight, false));
    const double fused = evaluate(flight.ground_truth, graph.trajectory(), {}).ape.rmse;
    std::printf(
        "radius %s: %d solves, %.1f iterations each, %d not converged; APE odometry "
        "%.3f m, fused %.3f m\n",
        radius.c_str(), graph.stats().solves,
        static_cast<double>(graph.stats().iterations) / graph.stats().solves,
        graph.stats().unconverged_solves, odometry, fused);
    EXPECT_LE(fused, odometry / 3.0) << "radius " << radius;
    return graph.stats();
  };
  const FusionStats wide = fuse_with_radius("1.0e8");
  const FusionStats narrow = fuse_with_radius("1.0e4");
  // Measured: 2 of 60 solves end unconverged at 1e8 (2.8 iterations each),
  // 8 at 1e4 (3.8 each).
  EXPECT_GE(narrow.unconverged_solves, 4) << "the test needs the over-damped case to mean anything";
  EXPECT_LE(2 * wide.unconverged_solves, narrow.unconverged_solves);
  EXPECT_LT(wide.iterations, 0.85 * narrow.iterations);
}

TEST(GlobalPoseGraph, RecoversTheLocalToWorldTransformFromExactData) {
  // Perfect odometry and fixes: the solution must be the truth and T_world_IR
  // the true take-off pose, whatever the fix pattern.
  DriftFlightConfig c = bridge_flight(4);
  c.scale_error = c.yaw_drift_deg_per_m = c.pitch_drift_deg_per_m = 0.0;
  c.position_noise_m_per_sqrt_m = c.rotation_noise_deg_per_sqrt_m = 0.0;
  c.fix_sigma_position_m = c.fix_sigma_rotation_deg = 0.0;
  const Pose T_new_old(Eigen::Vector3d(5.0, -2.0, 0.3), exp_so3(Eigen::Vector3d(0.0, 0.0, 0.7)));
  c.T_world_takeoff = T_new_old * c.T_world_takeoff;  // move the whole scene
  for (auto& b : c.bundle_positions) b = T_new_old * b;
  const DriftFlight flight = simulate_drift_flight(c);
  ASSERT_GT(flight.fixes.size(), 20u);
  const auto registries = make_registries();
  GlobalPoseGraph graph(fusion_config(kPaperFusion), *registries);
  fuse_streams(graph, streams_of(flight, false));
  const Vector6d error = boxminus(graph.T_world_IR(), flight.T_world_IR);
  EXPECT_LT(error.head<3>().norm(), 1e-6);
  EXPECT_LT(error.tail<3>().norm(), 1e-6);
  EXPECT_LT(evaluate(flight.ground_truth, graph.trajectory(), EvaluationOptions{}).ape.max, 1e-5);
}

// Fixes whose orientations are all pitched by 1 deg (a tag bias about a
// horizontal axis): with gravity_aligned the transform keeps the gravity-
// aligned truth's roll and pitch (yaw-only rotation); without, it tilts.
TEST(GlobalPoseGraph, GravityAlignedTransformKeepsTheVerticalOutOfTagTilt) {
  DriftFlightConfig c = bridge_flight(4);
  c.scale_error = c.yaw_drift_deg_per_m = c.pitch_drift_deg_per_m = 0.0;
  c.position_noise_m_per_sqrt_m = c.rotation_noise_deg_per_sqrt_m = 0.0;
  c.fix_sigma_position_m = c.fix_sigma_rotation_deg = 0.0;
  const DriftFlight flight = simulate_drift_flight(c);
  LoggedStreams streams = streams_of(flight, false);
  const Eigen::Quaterniond tilt(Eigen::AngleAxisd(M_PI / 180.0, Eigen::Vector3d::UnitY()));
  for (auto& fix : streams.fixes) fix.pose.q = tilt * fix.pose.q;
  const auto registries = make_registries();
  const auto vertical_error_deg = [&](bool gravity_aligned) {
    const std::string yaml = paper_fusion_with(std::string("  gravity_aligned: ") +
                                               (gravity_aligned ? "true" : "false") + "\n");
    GlobalPoseGraph graph(fusion_config(yaml), *registries);
    fuse_streams(graph, streams);
    const Eigen::Vector3d z = graph.T_world_IR().q * Eigen::Vector3d::UnitZ();
    return std::acos(std::clamp(z.z(), -1.0, 1.0)) * 180.0 / M_PI;
  };
  EXPECT_LT(vertical_error_deg(true), 1e-9);
  // Without: the fixes' positions along 100 m hold the tilt to ~0.3 deg.
  EXPECT_GT(vertical_error_deg(false), 0.2);
}

// One fix in ten is 2 m off (a planar-ambiguity flip) and the odometry
// drifts like our SVIO (0.5 % scale, 0.01 deg/m yaw): the gate drops the
// outliers and the fused error falls. (With the drift flight's default 2 %
// and 0.08 deg/m the prediction is a metre off after a span and the gate
// drops good fixes too: it is off by default.)
TEST(GlobalPoseGraph, FixGateDropsOutlyingFixes) {
  DriftFlightConfig c = bridge_flight(5);
  c.scale_error = 0.005;
  c.yaw_drift_deg_per_m = 0.01;
  c.fix_outlier_probability = 0.1;
  c.fix_outlier_m = 2.0;
  const DriftFlight flight = simulate_drift_flight(c);
  const auto registries = make_registries();
  const auto fuse = [&](double gate_m) {
    GlobalPoseGraph graph(fusion_config(paper_fusion_with(
                              "  fix_gate: {position_m: " + std::to_string(gate_m) + "}\n")),
                          *registries);
    fuse_streams(graph, streams_of(flight, false));
    const double ape = evaluate(flight.ground_truth, graph.online_trajectory(), {}).ape.rmse;
    std::printf("gate %.1f m: %d fixes attached, %d gated, online APE %.3f m\n", gate_m,
                graph.stats().measurements_attached, graph.stats().measurements_gated, ape);
    return std::make_pair(graph.stats(), ape);
  };
  const auto [open, open_ape] = fuse(0.0);
  const auto [gated, gated_ape] = fuse(0.5);
  EXPECT_EQ(open.measurements_gated, 0);
  EXPECT_GE(gated.measurements_gated, 2);
  // 2 m outliers against a 0.5 m gate: at most the ~10 % outliers go.
  EXPECT_LE(gated.measurements_gated, open.measurements_attached / 5);
  EXPECT_LT(gated_ape, 0.8 * open_ape);
}

// One fix in ten flipped (2 m up and tilted 30 deg, as a planar ambiguity
// does): the tilt gate drops exactly those, from the first on, and the online
// error falls; the good fixes (0.5 deg noise) and the odometry's tilt drift
// (0.01 deg/m, 1 deg over the flight) stay well inside 5 deg.
TEST(GlobalPoseGraph, TiltGateDropsFlippedFixes) {
  const DriftFlight flight = simulate_drift_flight(bridge_flight(7));
  LoggedStreams streams = streams_of(flight, false);
  ASSERT_GT(streams.fixes.size(), 30u);
  const Eigen::Quaterniond flip(Eigen::AngleAxisd(30.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()));
  int flipped = 0;
  for (std::size_t i = 0; i < streams.fixes.size(); i += 10, ++flipped) {
    streams.fixes[i].pose.q = flip * streams.fixes[i].pose.q;
    streams.fixes[i].pose.p.z() += 2.0;
  }
  const auto registries = make_registries();
  const auto fuse = [&](double tilt_deg) {
    GlobalPoseGraph graph(fusion_config(paper_fusion_with(
                              "  fix_gate: {tilt_deg: " + std::to_string(tilt_deg) + "}\n")),
                          *registries);
    fuse_streams(graph, streams);
    const double ape = evaluate(flight.ground_truth, graph.online_trajectory(), {}).ape.rmse;
    std::printf("tilt gate %.0f deg: %d attached, %d gated (%d by tilt), online APE %.3f m\n",
                tilt_deg, graph.stats().measurements_attached, graph.stats().measurements_gated,
                graph.stats().measurements_tilt_gated, ape);
    return std::make_pair(graph.stats(), ape);
  };
  const auto [open, open_ape] = fuse(0.0);
  const auto [gated, gated_ape] = fuse(5.0);
  EXPECT_EQ(open.measurements_gated, 0);
  EXPECT_EQ(gated.measurements_tilt_gated, flipped);
  EXPECT_EQ(gated.measurements_gated, flipped);
  EXPECT_EQ(gated.measurements_attached, open.measurements_attached - flipped);
  EXPECT_LT(gated_ape, 0.8 * open_ape);
}

// One bad fix opens a pass by a bundle: the solve bends the fix-less nodes of
// the 28 s before it towards that fix (0.5 m up), and the 20 good fixes after
// it pin only their own nodes. The recency average over all free nodes then
// carries the bend (~0.3 m) on down the next leg; taken from the nodes with a
// fix it is the pass's mean, off by the bad fix's share (~0.5 m / 21).
TEST(GlobalPoseGraph, TransformFromFixNodesIgnoresTheBentChainBeforeAPass) {
  const auto registries = make_registries();
  const auto online_height_error = [&](bool from_fixes) {
    GlobalPoseGraph graph(fusion_config(std::string(R"(
fusion:
  horizon_s: 120
  transform_time_constant_s: 10
  transform_from_fixes: )") + (from_fixes ? "true" : "false") +
                                        R"(
  solver: {max_iterations: 20, initial_trust_region_radius: 1.0e8}
  factors:
    - {type: relative_pose, source: svio, weight: {policy: fixed, value: 0.1}}
    - {type: absolute_pose, source: atm, weight: {policy: fixed, value: 0.9}}
)"),
                          *registries);
    // Exact odometry along x at 1 m/s, 10 Hz; the IR frame is the world.
    for (int k = 0; k <= 400; ++k) {
      const double t = 0.1 * k;
      const bool first_pass = k <= 20, second_pass = k >= 300 && k <= 320;
      if (first_pass || second_pass) {
        const double z = k == 300 ? 0.5 : 0.0;  // the second pass opens with a bad fix
        graph.add_measurement("atm", 100'000'000LL * k - 20'000'000,
                              {t - 0.02, 0.0, z, 0.0, 0.0, 0.0, 1.0});
      }
      graph.add_odometry(100'000'000LL * k,
                         Pose(Eigen::Vector3d(t, 0.0, 0.0), Eigen::Quaterniond::Identity()));
    }
    graph.finish();
    // The online output of the last leg (32-40 s, no fixes) is T_world_IR x odometry.
    const double error = std::abs(graph.online_trajectory().back().pose.p.z());
    std::printf("T_world_IR from %s: online height error on the last leg %.3f m\n",
                from_fixes ? "the fix nodes" : "all free nodes", error);
    return error;
  };
  EXPECT_GT(online_height_error(false), 0.15);
  EXPECT_LT(online_height_error(true), 0.05);
}

// SVIO restarts at 20 s and its IR position comes back 2 m off sideways;
// tags at the start and at 30-32 s. With the motion across the restart cut
// (the default) the 2 m step stays at the restart and the 10 s before it are
// not bent towards it; trusted like any other odometry (scale 1) the step is
// spread along the chain on both sides.
TEST(GlobalPoseGraph, TheChainIsNotTrustedAcrossAnOdometryRestart) {
  const auto registries = make_registries();
  const auto worst_before_restart = [&](const char* scale) {
    GlobalPoseGraph graph(fusion_config(std::string(R"(
fusion:
  horizon_s: 120
  restart_information_scale: )") + scale +
                                        R"(
  solver: {max_iterations: 20, initial_trust_region_radius: 1.0e8}
  factors:
    - {type: relative_pose, source: svio, weight: {policy: fixed, value: 0.1}}
    - {type: absolute_pose, source: atm, weight: {policy: fixed, value: 0.9}}
)"),
                          *registries);
    for (int k = 0; k <= 350; ++k) {
      const double t = 0.1 * k;
      if (k <= 20 || (k >= 300 && k <= 320))
        graph.add_measurement("atm", 100'000'000LL * k - 20'000'000,
                              {t - 0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0});
      const double y = k >= 200 ? 2.0 : 0.0;  // the restart's offset
      graph.add_odometry(100'000'000LL * k,
                         Pose(Eigen::Vector3d(t, y, 0.0), Eigen::Quaterniond::Identity()), nullptr,
                         k == 200);
    }
    graph.finish();
    double worst = 0.0;
    for (const StampedPose& p : graph.trajectory())
      if (p.t >= 10'000'000'000LL && p.t < 20'000'000'000LL)
        worst = std::max(worst, std::abs(p.pose.p.y()));
    std::printf("restart_information_scale %s: worst sideways error in the 10 s before it %.3f m\n",
                scale, worst);
    return worst;
  };
  // Measured 0.038 m (the default, a break) against 1.44 m (trusted); 1/400
  // of the information still gave 1.52 m: the chain's bending is that soft.
  EXPECT_LT(worst_before_restart("1.0e-6"), 0.1);
  EXPECT_GT(worst_before_restart("1.0"), 1.0);
}

// Odometry far off (10 % scale error) makes every fix look like an outlier
// once the first pass is over; after reopen_after drops in a row the gate
// takes one: a third of the fixes and more still arrive.
TEST(GlobalPoseGraph, FixGateReopensAfterDropsInARow) {
  DriftFlightConfig c = bridge_flight(6);
  c.scale_error = 0.1;
  const DriftFlight flight = simulate_drift_flight(c);
  const auto registries = make_registries();
  GlobalPoseGraph graph(fusion_config(paper_fusion_with(
                            "  fix_gate: {position_m: 0.2, growth_per_m: 0.0, reopen_after: 3}\n")),
                        *registries);
  fuse_streams(graph, streams_of(flight, false));
  std::printf("%zu fixes: %d attached, %d gated\n", flight.fixes.size(),
              graph.stats().measurements_attached, graph.stats().measurements_gated);
  EXPECT_GT(graph.stats().measurements_gated, 0);
  EXPECT_GT(graph.stats().measurements_attached, static_cast<int>(flight.fixes.size()) / 3);
  EvaluationOptions origin;
  origin.alignment = Alignment::kOrigin;
  EXPECT_LT(evaluate(flight.ground_truth, graph.trajectory(), {}).ape.rmse,
            evaluate(flight.ground_truth, flight.odometry, origin).ape.rmse / 3.0);
}

TEST(GlobalPoseGraph, FixBetweenOdometryStampsGetsAnInterpolatedNode) {
  const auto registries = make_registries();
  GlobalPoseGraph graph(fusion_config(kPaperFusion), *registries);
  // Odometry moves 1 m along x per 0.1 s; a fix at 0.15 s says x = 11.5 in the
  // world, i.e. T_world_IR is a 10 m shift.
  for (int k = 0; k <= 4; ++k) {
    if (k == 2) {
      const std::vector<double> fix = {11.5, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0};
      graph.add_measurement("atm", 150'000'000, fix);
    }
    graph.add_odometry(100'000'000LL * k,
                       Pose(Eigen::Vector3d(k, 0, 0), Eigen::Quaterniond::Identity()));
  }
  graph.finish();
  EXPECT_EQ(graph.stats().interpolated_nodes, 1);
  EXPECT_EQ(graph.stats().measurements_attached, 1);
  EXPECT_LT((graph.T_world_IR().p - Eigen::Vector3d(10.0, 0, 0)).norm(), 1e-6);
  const Trajectory fused = graph.trajectory();
  ASSERT_EQ(fused.size(), 5u);  // the interpolated node is not an output pose
  EXPECT_NEAR(fused[2].pose.p.x(), 12.0, 1e-6);
  // Before the fix arrived, poses were output with the initial T_world_IR.
  EXPECT_NEAR(graph.online_trajectory()[0].pose.p.x(), 0.0, 1e-12);
  EXPECT_NEAR(graph.online_trajectory()[4].pose.p.x(), 14.0, 1e-6);
}

TEST(GlobalPoseGraph, MeasurementsFarFromOdometryAreNotAssociated) {
  const auto registries = make_registries();
  GlobalPoseGraph graph(fusion_config(kPaperFusion), *registries);
  const std::vector<double> fix = {0, 0, 0, 0, 0, 0, 1};
  graph.add_odometry(0, Pose());
  graph.add_measurement("atm", 500'000'000, fix);  // inside a 1 s odometry gap
  graph.add_odometry(1'000'000'000, Pose());
  graph.add_measurement("gps", 1'000'000'000, fix);  // no factor takes it
  graph.finish();
  EXPECT_EQ(graph.stats().measurements_unassociated, 1);
  EXPECT_EQ(graph.stats().measurements_unused, 1);
  EXPECT_EQ(graph.stats().measurements_attached, 0);
}

TEST(GlobalPoseGraph, HorizonBoundsTheProblem) {
  const std::string config = R"(
fusion:
  horizon_s: 10
  factors:
    - {type: relative_pose, weight: {policy: fixed, value: 0.1}}
    - {type: absolute_pose, source: atm, weight: {policy: fixed, value: 0.9}}
)";
  const auto registries = make_registries();
  GlobalPoseGraph graph(fusion_config(config), *registries);
  const std::vector<double> fix = {0, 0, 0, 0, 0, 0, 1};
  for (int k = 0; k < 3000; ++k) {  // 100 s at 30 Hz, a fix every 5 s
    if (k % 150 == 0) graph.add_measurement("atm", k * 33'333'333LL, fix);
    graph.add_odometry(k * 33'333'333LL, Pose());
  }
  graph.finish();
  // At most ~10 s of nodes (300) plus a few fixes are ever in the problem.
  EXPECT_LE(graph.stats().last_solve.residual_blocks, 310);
  EXPECT_GE(graph.stats().last_solve.residual_blocks, 290);
  EXPECT_EQ(graph.stats().solves, 20);  // one per fix; nothing new for a final one
}

TEST(GlobalPoseGraph, CovarianceWeightsNeedCovariances) {
  const std::string config = R"(
fusion:
  factors:
    - {type: relative_pose, weight: {policy: covariance}}
    - {type: absolute_pose, source: atm, weight: {policy: covariance}}
)";
  const auto registries = make_registries();
  const DriftFlight flight = simulate_drift_flight(bridge_flight(5));
  GlobalPoseGraph without(fusion_config(config), *registries);
  EXPECT_THROW(fuse_streams(without, streams_of(flight, false)), Error);
  GlobalPoseGraph with(fusion_config(config), *registries);
  fuse_streams(with, streams_of(flight, true));
  EvaluationOptions origin;
  origin.alignment = Alignment::kOrigin;
  const double odom = evaluate(flight.ground_truth, flight.odometry, origin).ape.rmse;
  const double fused =
      evaluate(flight.ground_truth, with.trajectory(), EvaluationOptions{}).ape.rmse;
  std::printf("covariance policy: odometry %.3f m, fused %.3f m\n", odom, fused);
  EXPECT_LE(fused, odom / 3.0);
}

// A level flight along x whose odometry climbs 1 cm per 10 cm step, a fix at
// the origin and a barometer reading `reading` every tenth step (from step
// `first_reading` on) through the altitude plugin's factor `type`.
std::unique_ptr<GlobalPoseGraph> level_flight_with_barometer(const Registries& registries,
                                                             const std::string& type,
                                                             double reading, int first_reading) {
  const std::string config = R"(
fusion:
  factors:
    - {type: relative_pose, weight: {policy: fixed, value: 1.0}, sigma: [0.1, 0.1, 0.1, 0.01, 0.01, 0.01]}
    - {type: absolute_pose, source: atm, weight: {policy: fixed, value: 1.0}, sigma: 0.01}
    - {type: )" + type + R"(, source: baro, weight: {policy: fixed, value: 1.0}, sigma: 0.01}
)";
  auto graph = std::make_unique<GlobalPoseGraph>(fusion_config(config), registries);
  graph->add_measurement("atm", 0, {0, 0, 0, 0, 0, 0, 1});
  for (int k = 0; k <= 100; ++k) {
    if (k % 10 == 0 && k >= first_reading)
      graph->add_measurement("baro", k * 100'000'000LL, {reading});
    graph->add_odometry(k * 100'000'000LL, Pose(Eigen::Vector3d(0.1 * k, 0, 0.01 * k),
                                                Eigen::Quaterniond::Identity()));
  }
  graph->finish();
  return graph;
}

TEST(GlobalPoseGraph, PluginFactorTakesPartInTheSolve) {
  // Altitude fixes alone pin the height of the odometry, which drifts in z.
  auto registries = make_registries();
  registries->load_plugin(std::string(FMC_PLUGIN_DIR) + "/libfmc_altitude_factor.so");
  const auto graph = level_flight_with_barometer(*registries, "altitude", 0.0, 10);
  EXPECT_LT(std::abs(graph->trajectory().back().pose.p.z()), 0.02)
      << "the odometry alone says 1.0 m";
  EXPECT_GT(graph->stats().measurements_attached, 10);
}

TEST(GlobalPoseGraph, APluginStateIsSharedByItsFactors) {
  // baro_altitude ties a pose and the barometer's zero (altitude_offset, one
  // state of the graph): a barometer 3 m off reads the same height all along,
  // so the level flight stays level (the climbing odometry is corrected) and
  // the zero comes out at 3 m (the fix at the origin holds the height).
  auto registries = make_registries();
  registries->load_plugin(std::string(FMC_PLUGIN_DIR) + "/libfmc_altitude_factor.so");
  const auto graph = level_flight_with_barometer(*registries, "baro_altitude", 3.0, 0);
  // Eleven readings of 1 cm sigma, the first at the fix, against odometry of
  // 10 cm sigma per step: the last height within 2 cm of the first.
  EXPECT_LT(std::abs(graph->trajectory().back().pose.p.z()), 0.02)
      << "the odometry alone says 1.0 m";
  int zeros = 0;
  for (const auto& [key, state] : graph->graph().states()) {
    if (std::string(state.kind.name) != "altitude_offset") continue;
    ++zeros;
    EXPECT_NEAR(state.values[0], 3.0, 0.02);
  }
  EXPECT_EQ(zeros, 1) << "one zero, shared by every reading";
}

TEST(GlobalPoseGraph, DefaultWeightsAreThePapers) {
  const auto registries = make_registries();
  const GlobalPoseGraph graph(
      fusion_config(
          "fusion:\n  factors:\n    - {type: relative_pose}\n    - {type: absolute_pose}\n"),
      *registries);
  EXPECT_DOUBLE_EQ(graph.graph().group("relative_pose").weight, 0.1);
  EXPECT_DOUBLE_EQ(graph.graph().group("absolute_pose").weight, 0.9);
  EXPECT_TRUE(graph.consumes("svio"));
  EXPECT_TRUE(graph.consumes("atm"));
}

TEST(GlobalPoseGraph, ConfigErrorsNameTheKey) {
  const auto registries = make_registries();
  const auto error_of = [&](const std::string& yaml) {
    try {
      GlobalPoseGraph graph(fusion_config(yaml), *registries);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(error_of("fusion:\n  factors:\n    - {type: relativ_pose}\n")
                .find("fusion.yaml:3: fusion.factors[0].type: unknown factor type 'relativ_pose'; "
                      "did you mean "
                      "'relative_pose'? (valid: absolute_pose, anchored_bundle_tag, bundle_tag, "
                      "imu_preintegration, "
                      "marginalization_prior, "
                      "relative_pose, stereo_depth, stereo_reprojection, tag_photometric_patch)"),
            std::string::npos);
  EXPECT_NE(error_of("fusion:\n  horizon: 3\n  factors: []\n")
                .find("unknown key 'horizon'; did you mean 'horizon_s'?"),
            std::string::npos);
  EXPECT_NE(error_of("fusion:\n  horizon_s: 3\n").find("fusion: missing required key 'factors'"),
            std::string::npos);
  EXPECT_NE(error_of("fusion:\n  factors:\n    - {type: absolute_pose}\n")
                .find("needs at least one factor between consecutive poses"),
            std::string::npos);
  EXPECT_NE(error_of("fusion:\n  solver: {initial_trust_region_radius: 0}\n  factors: []\n")
                .find("fusion.yaml:2: fusion.solver.initial_trust_region_radius: must be positive"),
            std::string::npos);
  EXPECT_NE(error_of("fusion:\n  gravity_aligned: maybe\n  factors: []\n").find("fusion.yaml:2"),
            std::string::npos);
  EXPECT_NE(error_of("fusion:\n  fix_gate: {position_m: -1}\n  factors: []\n")
                .find("fusion.yaml:2: fusion.fix_gate.position_m: must be zero (off) or positive"),
            std::string::npos);
  EXPECT_NE(error_of("fusion:\n  fix_gate: {tilt_deg: 180}\n  factors: []\n")
                .find("fusion.yaml:2: fusion.fix_gate.tilt_deg: must be zero (off) or an angle"),
            std::string::npos);
  EXPECT_NE(error_of("fusion:\n  fix_gate: {reopen_aftr: 3}\n  factors: []\n")
                .find("did you mean 'reopen_after'"),
            std::string::npos);
  EXPECT_NE(error_of("fusion:\n  factors:\n    - {type: relative_pose, wieght: 1}\n")
                .find("unknown key 'wieght'; did you mean 'weight'?"),
            std::string::npos);
}

}  // namespace
}  // namespace fmc
