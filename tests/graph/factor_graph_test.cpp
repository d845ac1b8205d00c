#include "graph/solver/factor_graph.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "core/pose_manifold.hpp"
#include "tests/support/factor_samples.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

// A small chain: 20 poses, relative factors, absolute factors at both ends,
// perturbed initial values.
FactorGraph make_chain(std::mt19937_64& rng) {
  FactorGraph graph;
  graph.set_group({"odometry", "{type: trivial}", 0.1});
  graph.set_group({"fixes", "{type: huber, scale: 1.0}", 0.9});
  std::vector<Pose> truth;
  for (int i = 0; i < 20; ++i) truth.push_back(test::random_pose(rng, 3.0));
  std::normal_distribution<double> n(0.0, 0.2);
  for (int i = 0; i < 20; ++i) {
    Vector6d delta;
    for (int k = 0; k < 6; ++k) delta[k] = n(rng);
    graph.add_state(i, {StateKind::kPose, i, test::pose_block(boxplus(truth[i], delta)), false});
  }
  for (int i = 0; i + 1 < 20; ++i) {
    graph.add_record({"relative_pose",
                      "svio",
                      "odometry",
                      i + 1,
                      {StateKey(i), StateKey(i + 1)},
                      test::pose_block(truth[i].inverse() * truth[i + 1]),
                      identity_sqrt_information(6),
                      1.0});
  }
  for (const int i : {0, 19}) {
    graph.add_record({"absolute_pose",
                      "atm",
                      "fixes",
                      i,
                      {StateKey(i)},
                      test::pose_block(truth[i]),
                      identity_sqrt_information(6),
                      1.0});
  }
  return graph;
}

TEST(FactorGraph, SolvesAChainToTheTruth) {
  std::mt19937_64 rng(1);
  FactorGraph graph = make_chain(rng);
  const auto registries = make_registries();
  SolverSettings settings;
  settings.max_iterations = 50;
  const SolveReport report = graph.solve(*registries, settings);
  ASSERT_TRUE(report.usable) << report.message;
  EXPECT_EQ(report.residual_blocks, 21);
  EXPECT_LT(report.final_cost, 1e-12);
  ASSERT_EQ(report.groups.size(), 2u);
  EXPECT_EQ(report.groups[0].group, "fixes");
  EXPECT_EQ(report.groups[0].residual_blocks, 2);
  EXPECT_EQ(report.groups[1].residual_dimension, 19 * 6);
}

// A chain of poses with relative factors of noise 0.01 and an absolute fix of
// noise 0.1 on every pose, identity information, started at the paper's
// weights (0.1 / 0.9): the residual policy's fixed point is the variance
// component estimate omega = 1 / sigma^2 of each group (Forstner).
TEST(FactorGraph, ResidualPolicyRecoversTheNoiseLevelOfEachGroup) {
  std::mt19937_64 rng(5);
  constexpr double kRelativeSigma = 0.01, kAbsoluteSigma = 0.1;
  constexpr int kPoses = 200;
  FactorGraph graph;
  ResidualWeightPolicy::Settings settings;
  settings.rate = 1.0;
  settings.initial = 0.1;
  ResidualWeightPolicy relative_policy(settings);
  settings.initial = 0.9;
  ResidualWeightPolicy absolute_policy(settings);
  graph.set_group({"relative", "{type: trivial}", relative_policy.weight()});
  graph.set_group({"absolute", "{type: trivial}", absolute_policy.weight()});
  const auto noisy = [&rng](const Pose& pose, double sigma) {
    std::normal_distribution<double> noise(0.0, sigma);
    Vector6d delta;
    for (int k = 0; k < 6; ++k) delta[k] = noise(rng);
    return boxplus(pose, delta);
  };
  std::vector<Pose> truth{Pose()};
  for (int i = 1; i < kPoses; ++i) truth.push_back(truth.back() * test::random_pose(rng, 0.5));
  for (int i = 0; i < kPoses; ++i) {
    graph.add_state(i, {StateKind::kPose, i, test::pose_block(truth[i]), false});
    graph.add_record({"absolute_pose",
                      "atm",
                      "absolute",
                      i,
                      {StateKey(i)},
                      test::pose_block(noisy(truth[i], kAbsoluteSigma)),
                      identity_sqrt_information(6),
                      1.0});
    if (i == 0) continue;
    graph.add_record({"relative_pose",
                      "svio",
                      "relative",
                      i,
                      {StateKey(i - 1), StateKey(i)},
                      test::pose_block(noisy(truth[i - 1].inverse() * truth[i], kRelativeSigma)),
                      identity_sqrt_information(6),
                      1.0});
  }
  const auto registries = make_registries();
  SolverSettings solver;
  solver.group_diagnostics = true;
  solver.group_redundancy = true;
  for (int iteration = 0; iteration < 15; ++iteration) {
    const SolveReport report = graph.solve(*registries, solver);
    ASSERT_TRUE(report.usable) << report.message;
    ASSERT_EQ(report.groups.size(), 2u);
    // The redundancies sum to m - u = 6 (n - 1) + 6 n - 6 n; each estimate
    // spreads by at most sqrt(2 r / 32) = 6 here, so 5 % of the sum is > 6 sigma.
    EXPECT_NEAR(report.groups[0].redundancy + report.groups[1].redundancy, 6.0 * (kPoses - 1),
                0.05 * 6.0 * (kPoses - 1));
    for (const GroupDiagnostics& d : report.groups) {
      ResidualWeightPolicy& policy = d.group == "relative" ? relative_policy : absolute_policy;
      policy.update(d);
      graph.set_group({d.group, "{type: trivial}", policy.weight()});
    }
  }
  // Each chi-square has a few hundred degrees of freedom (relative spread
  // under 10 %); 25 % is well over 2 sigma.
  EXPECT_NEAR(relative_policy.weight() * kRelativeSigma * kRelativeSigma, 1.0, 0.25);
  EXPECT_NEAR(absolute_policy.weight() * kAbsoluteSigma * kAbsoluteSigma, 1.0, 0.25);
}

TEST(FactorGraph, SavedGraphReplaysBitForBit) {
  std::mt19937_64 rng(2);
  FactorGraph original = make_chain(rng);
  const std::string path = test::temp_path("graph.txt");
  original.save(path);
  FactorGraph replay = FactorGraph::load(path, *make_registries());
  ASSERT_EQ(replay.records().size(), original.records().size());
  ASSERT_EQ(replay.states().size(), original.states().size());
  const auto registries = make_registries();
  SolverSettings settings;
  original.solve(*registries, settings);
  replay.solve(*registries, settings);
  for (const auto& [key, state] : original.states()) {
    for (std::size_t i = 0; i < state.values.size(); ++i) {
      EXPECT_EQ(state.values[i], replay.state(key).values[i]) << "state " << key << " value " << i;
    }
  }
}

TEST(FactorGraph, RecordsAmongConstantStatesLeaveTheProblem) {
  std::mt19937_64 rng(3);
  FactorGraph graph = make_chain(rng);
  for (StateKey k = 0; k < 10; ++k) graph.state(k).constant = true;
  const auto registries = make_registries();
  const SolveReport report = graph.solve(*registries, SolverSettings{});
  // 9 relative factors between fixed poses and the fix on pose 0 are skipped.
  EXPECT_EQ(report.residual_blocks, 21 - 9 - 1);
}

TEST(FactorGraph, LoadRejectsBadLinesWithTheirNumber) {
  const std::string path = test::temp_path("bad_graph.txt");
  {
    std::ofstream out(path);
    out << "# fmc-svil factor graph v1\ngroup g 1 {type: trivial}\nstate 0 pose 0 0 1 2 3\n";
  }
  try {
    FactorGraph::load(path, *make_registries());
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), path + ":3: too few state values");
  }
}

// A state kind from a plugin: the altitude plugin's `altitude_offset` (a
// barometer's zero) is held, solved, saved and loaded like a built-in kind.
// Ten fixed poses read by a barometer 7.25 m off with 0.1 m of noise: the
// least-squares offset is the mean of the readings' offsets, 7.25 m to
// 0.1 / sqrt(10) = 0.03 m (here to the draw's own mean, to the solver's
// tolerance).
TEST(FactorGraph, APluginStateKindIsHeldAndSolved) {
  auto registries = make_registries();
  registries->load_plugin(std::string(FMC_PLUGIN_DIR) + "/libfmc_altitude_factor.so");
  ASSERT_TRUE(registries->state_kinds.contains("altitude_offset"));
  const StateKind offset_kind = registries->state_kinds.at("altitude_offset").value;
  EXPECT_EQ(offset_kind.parameter_size, 1);
  FactorGraph graph;
  graph.set_group({"baro", "{type: trivial}", 1.0});
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.1);
  constexpr double kOffsetM = 7.25;
  constexpr StateKey kOffsetKey = 100;
  graph.add_state(kOffsetKey, {offset_kind, 0, {0.0}, false});
  double mean_offset = 0.0;
  for (int i = 0; i < 10; ++i) {
    const Pose pose = test::random_pose(rng, 3.0);
    graph.add_state(i, {StateKind::kPose, i, test::pose_block(pose), true});
    const double reading = pose.p.z() + kOffsetM + noise(rng);
    mean_offset += (reading - pose.p.z()) / 10.0;
    graph.add_record({"baro_altitude",
                      "baro",
                      "baro",
                      i,
                      {StateKey(i), kOffsetKey},
                      {reading},
                      {1.0 / 0.1},
                      1.0});
  }
  const SolveReport report = graph.solve(*registries, SolverSettings{});
  ASSERT_TRUE(report.usable) << report.message;
  EXPECT_NEAR(graph.state(kOffsetKey).values[0], mean_offset, 1e-6);
  EXPECT_NEAR(graph.state(kOffsetKey).values[0], kOffsetM, 3.0 * 0.1 / std::sqrt(10.0));
  // Saved and loaded with the plugin, the state keeps its kind; without the
  // plugin the file names the kind it cannot read.
  const std::string path = test::temp_path("plugin_state_graph.txt");
  graph.save(path);
  const FactorGraph loaded = FactorGraph::load(path, *registries);
  EXPECT_TRUE(loaded.state(kOffsetKey).kind == offset_kind);
  EXPECT_EQ(loaded.state(kOffsetKey).values, graph.state(kOffsetKey).values);
  try {
    FactorGraph::load(path, *make_registries());
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown state kind 'altitude_offset'"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace fmc
