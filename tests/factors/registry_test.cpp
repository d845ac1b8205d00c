#include <gtest/gtest.h>

#include "factors/registries.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

using test::error_of;

TEST(Registries, BuiltinsAreAllRegisteredFromOneFunction) {
  const auto r = make_registries();
  for (const char* name : {"relative_pose", "absolute_pose"})
    EXPECT_TRUE(r->factors.contains(name)) << name;
  for (const char* name : {"trivial", "huber", "cauchy", "tukey", "soft_l1"})
    EXPECT_TRUE(r->losses.contains(name)) << name;
  for (const char* name : {"fixed", "covariance"})
    EXPECT_TRUE(r->weight_policies.contains(name)) << name;
  for (const auto& [name, entry] : r->factors.entries())
    EXPECT_FALSE(entry.description.empty()) << name;
}

TEST(Registries, UnknownTypeListsValidNamesAndSuggests) {
  const auto r = make_registries();
  const ConfigNode node = ConfigNode::parse("{type: hubr, scale: 1}", "loss.yaml");
  const std::string message = error_of([&] { r->create_loss(node); });
  EXPECT_NE(message.find("loss.yaml:1: type: unknown loss function 'hubr'"), std::string::npos)
      << message;
  EXPECT_NE(message.find("did you mean 'huber'"), std::string::npos) << message;
  EXPECT_NE(message.find("valid: cauchy, huber, soft_l1, trivial, tukey"), std::string::npos)
      << message;
  EXPECT_NE(error_of([&] { r->factors.at("relative_pos"); }).find("did you mean 'relative_pose'"),
            std::string::npos);
}

TEST(Registries, LossKeysAreChecked) {
  const auto r = make_registries();
  const ConfigNode node = ConfigNode::parse("{type: huber, scael: 2}", "loss.yaml");
  const std::string message = error_of([&] { r->create_loss(node); });
  EXPECT_NE(message.find("unknown key 'scael'; did you mean 'scale'?"), std::string::npos)
      << message;
}

TEST(Registries, LossesBehaveAsNamed) {
  const auto r = make_registries();
  double rho[3];
  r->create_loss(ConfigNode::parse("{type: huber, scale: 1.0}", "x"))->Evaluate(9.0, rho);
  EXPECT_NEAR(rho[0], 2.0 * 3.0 - 1.0, 1e-12);  // Huber: 2 a |r| - a^2 outside, a = 1, |r| = 3
  r->create_loss(ConfigNode::parse("{type: trivial}", "x"))->Evaluate(9.0, rho);
  EXPECT_DOUBLE_EQ(rho[0], 9.0);
  r->create_loss(ConfigNode::parse("{type: tukey, scale: 1.0}", "x"))->Evaluate(100.0, rho);
  EXPECT_NEAR(rho[0], 1.0 / 3.0, 1e-12);  // constant a^2 / 3 beyond the scale
}

TEST(Registries, WeightPolicies) {
  const auto r = make_registries();
  const auto fixed =
      r->create_weight_policy(ConfigNode::parse("{policy: fixed, value: 0.9}", "w.yaml"));
  EXPECT_DOUBLE_EQ(fixed->weight(), 0.9);
  EXPECT_FALSE(fixed->uses_measurement_covariance());
  const auto cov = r->create_weight_policy(ConfigNode::parse("{policy: covariance}", "w.yaml"));
  EXPECT_DOUBLE_EQ(cov->weight(), 1.0);
  EXPECT_TRUE(cov->uses_measurement_covariance());
  EXPECT_NE(error_of([&] {
              r->create_weight_policy(ConfigNode::parse("{policy: fixed, value: -1}", "w.yaml"));
            }).find("w.yaml:1: value: weight must be in [0, 1e6]"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              r->create_weight_policy(ConfigNode::parse("1e308", "w.yaml"));
            }).find("weight must be in [0, 1e6]"),
            std::string::npos);
  const auto shorthand = r->create_weight_policy(ConfigNode::parse("0.7", "w.yaml"));
  EXPECT_DOUBLE_EQ(shorthand->weight(), 0.7);
  EXPECT_FALSE(shorthand->wants_diagnostics());

  auto residual = r->create_weight_policy(
      ConfigNode::parse("{policy: residual, initial: 1, rate: 1, max: 10}", "w.yaml"));
  EXPECT_TRUE(residual->wants_diagnostics());
  EXPECT_FALSE(residual->uses_measurement_covariance());
  GroupDiagnostics d;
  d.residual_dimension = 100;
  d.redundancy = 50.0;
  d.chi_square = 200.0;  // 4x the 50 expected: the variance factor is 4
  EXPECT_TRUE(residual->update(d));
  EXPECT_DOUBLE_EQ(residual->weight(), 0.25);
  d.chi_square = 1.0;  // would be 50: held at max
  residual->update(d);
  EXPECT_DOUBLE_EQ(residual->weight(), 10.0);
  d.redundancy = 4.0;  // too little redundancy to judge: kept
  d.chi_square = 1e6;
  EXPECT_FALSE(residual->update(d));
  EXPECT_DOUBLE_EQ(residual->weight(), 10.0);
  d.redundancy = -1.0;  // not computed: kept
  EXPECT_FALSE(residual->update(d));
  d.redundancy = 50.0;
  auto damped = r->create_weight_policy(
      ConfigNode::parse("{policy: residual, rate: 0.5, covariance: true}", "w.yaml"));
  EXPECT_TRUE(damped->uses_measurement_covariance());
  d.residual_dimension = 100;
  d.chi_square = 200.0;
  damped->update(d);
  EXPECT_NEAR(damped->weight(), 0.5, 1e-12);  // halfway in the log from 1 to 0.25
  EXPECT_NE(error_of([&] {
              r->create_weight_policy(ConfigNode::parse("{policy: residual, rate: 0}", "w.yaml"));
            }).find("rate: must be in (0, 1]"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              r->create_weight_policy(ConfigNode::parse("{policy: adaptiv}", "w.yaml"));
            }).find("unknown weight policy 'adaptiv'"),
            std::string::npos);
}

TEST(Registries, PluginLoadsAndRegistersAtRunTime) {
  auto r = make_registries();
  EXPECT_FALSE(r->factors.contains("altitude"));
  const ConfigNode config = ConfigNode::parse("plugins: [libfmc_altitude_factor.so]",
                                              std::string(FMC_PLUGIN_DIR) + "/p.yaml");
  r->load_plugins(config);
  ASSERT_TRUE(r->factors.contains("altitude"));
  ASSERT_EQ(r->plugins().size(), 1u);
  FactorRecord record{"altitude", "baro", "altitude", 0, {0}, {2.0}, {0.5}, 1.0};
  auto cost = r->factors.at("altitude").value->create_cost(record);
  double pose[7] = {0, 0, 3.0, 0, 0, 0, 1};
  double* blocks[] = {pose};
  double residual = 0;
  ASSERT_TRUE(cost->Evaluate(blocks, &residual, nullptr));
  EXPECT_DOUBLE_EQ(residual, 0.5);  // (3 - 2) / sigma with sqrt-information 0.5
}

TEST(Registries, BadPluginIsAClearError) {
  auto r = make_registries();
  const ConfigNode config =
      ConfigNode::parse("plugins: [/nonexistent/libnope.so]", "pipeline.yaml");
  const std::string message = error_of([&] { r->load_plugins(config); });
  EXPECT_NE(
      message.find("pipeline.yaml:1: plugins[0]: /nonexistent/libnope.so: cannot load plugin"),
      std::string::npos)
      << message;
  // A shared library that is not a plugin.
  const std::string not_plugin = error_of([&] { r->load_plugin("libm.so.6"); });
  EXPECT_NE(not_plugin.find("not an fmc-svil plugin"), std::string::npos) << not_plugin;
}

TEST(FactorRecords, SizeMismatchIsAnError) {
  const auto r = make_registries();
  FactorRecord record{"absolute_pose", "atm", "absolute_pose", 0, {0}, {1, 2, 3}, {}, 1.0};
  const std::string message =
      error_of([&] { r->factors.at("absolute_pose").value->create_cost(record); });
  EXPECT_NE(message.find("expects a measurement of 7 values, has 3"), std::string::npos) << message;
}

}  // namespace
}  // namespace fmc
