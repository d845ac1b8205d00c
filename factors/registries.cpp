#include "factors/registries.hpp"

#include <dlfcn.h>

#include "factors/anchored_bundle_tag_factor.hpp"
#include "factors/bundle_tag_factor.hpp"
#include "factors/imu_preintegration.hpp"
#include "factors/marginalization_prior.hpp"
#include "factors/plugin_api.hpp"
#include "factors/pose_factors.hpp"
#include "factors/stereo_reprojection_factor.hpp"
#include "factors/tag_photometric_factor.hpp"

namespace fmc {
namespace {

// A fixed group weight, 0 (the group off, an ablation) to 1e6: beyond, the
// information overflows what the solver's scaling can take.
double fixed_weight(const ConfigNode& value) {
  const double w = value.as<double>();
  if (!(w >= 0.0 && w <= 1e6)) value.fail("weight must be in [0, 1e6]");
  return w;
}

}  // namespace

PluginLibrary::PluginLibrary(const std::string& path) : path_(path) {
  handle_ = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
  if (handle_ == nullptr) {
    const char* reason = dlerror();
    throw Error(path + ": cannot load plugin: " + (reason ? reason : "unknown dlopen error"));
  }
}

PluginLibrary::~PluginLibrary() {
  if (handle_ != nullptr) dlclose(handle_);
}

PluginLibrary::PluginLibrary(PluginLibrary&& other) noexcept
    : path_(std::move(other.path_)), handle_(other.handle_) {
  other.handle_ = nullptr;
}

void* PluginLibrary::symbol(const char* name) const { return dlsym(handle_, name); }

Registries::Registries() = default;

void Registries::load_plugin(const std::string& path) {
  PluginLibrary library(path);
  const auto abi =
      reinterpret_cast<FmcPluginAbiVersionFn>(library.symbol("fmc_plugin_abi_version"));
  const auto entry = reinterpret_cast<FmcRegisterPluginFn>(library.symbol("fmc_register_plugin"));
  if (abi == nullptr || entry == nullptr) {
    throw Error(path +
                ": not an fmc-svil plugin (needs extern \"C\" fmc_plugin_abi_version and "
                "fmc_register_plugin)");
  }
  if (abi() != kPluginAbiVersion) {
    throw Error(path + ": plugin ABI version " + std::to_string(abi()) + ", expected " +
                std::to_string(kPluginAbiVersion));
  }
  entry(*this);
  plugins_.push_back(std::move(library));
}

void Registries::load_plugins(const ConfigNode& root) {
  const auto list = root.find("plugins");
  if (!list) return;
  for (const auto& item : list->elements()) {
    const std::string path = resolve_path(root.directory(), item.as<std::string>());
    try {
      load_plugin(path);
    } catch (const Error& e) {
      item.fail(e.what());
    }
  }
}

std::unique_ptr<ceres::LossFunction> Registries::create_loss(const ConfigNode& node) const {
  return losses.at_config(node).value(node);
}

std::unique_ptr<WeightPolicy> Registries::create_weight_policy(const ConfigNode& node) const {
  if (node.is_scalar())  // `weight: 0.9` is short for {policy: fixed, value: 0.9}
    return std::make_unique<FixedWeightPolicy>(fixed_weight(node));
  node.expect_map();
  const ConfigNode policy = node["policy"];
  const auto& entry = weight_policies.at(policy.as<std::string>(), &policy);
  std::vector<std::string> allowed = {"policy"};
  for (const auto& k : entry.keys) allowed.push_back(k.key);
  node.expect_keys(allowed);
  return entry.value(node);
}

std::vector<ConfigKeyDoc> common_factor_keys() {
  return {{"name", "group name (default: the type); loss and weight apply per group"},
          {"source", "measurement stream feeding it (e.g. svio, atm)"},
          {"weight",
           "W | {policy: fixed, value: W} | {policy: covariance, scale: S} | {policy: residual}"},
          {"loss", "{type: huber|cauchy|tukey|trivial, scale: S}"},
          {"sigma", "residual standard deviation(s): a number or one per residual entry"}};
}

namespace {

double positive_scale(const ConfigNode& node) {
  const double scale = node.get_or<double>("scale", 1.0);
  if (!(scale > 0.0)) node["scale"].fail("loss scale must be positive");
  return scale;
}

template <typename Loss>
LossFactory scaled_loss() {
  return [](const ConfigNode& node) -> std::unique_ptr<ceres::LossFunction> {
    return std::make_unique<Loss>(positive_scale(node));
  };
}

}  // namespace

void register_builtins(Registries& r) {
  r.state_kinds.add({StateKind::kPose.name,
                     "a body pose [p, q_xyzw] (manifold R^3 x SO(3))",
                     {},
                     StateKind::kPose});
  r.state_kinds.add({StateKind::kSpeedBias.name,
                     "velocity and the accelerometer and gyroscope biases [v, b_a, b_g]",
                     {},
                     StateKind::kSpeedBias});
  r.state_kinds.add({StateKind::kInverseDepth.name,
                     "a landmark's inverse depth along its anchor bearing (1/m)",
                     {},
                     StateKind::kInverseDepth});
  r.state_kinds.add({StateKind::kTagResponse.name,
                     "one tag's black level and contrast in one camera [a, b] (DN)",
                     {},
                     StateKind::kTagResponse});
  r.state_kinds.add({StateKind::kWorldAnchor.name,
                     "the world anchor of the odometry frame IR [p, yaw] (T_world_IR, 4 dof)",
                     {},
                     StateKind::kWorldAnchor});
  std::vector<ConfigKeyDoc> pose_keys = common_factor_keys();
  r.factors.add({"relative_pose",
                 "Eq. 24: odometry motion T_k^-1 T_k+1 between consecutive world poses (6-dof)",
                 pose_keys, std::make_shared<RelativePoseFactor>()});
  r.factors.add({"absolute_pose", "Eq. 25: a world pose measurement (tag fix) of one node (6-dof)",
                 pose_keys, std::make_shared<AbsolutePoseFactor>()});
  r.factors.add({"bundle_tag",
                 "one tag corner in one camera against the body's world pose (pixels, through "
                 "the distortion model; tightly coupled tags)",
                 pose_keys, std::make_shared<BundleTagFactor>()});
  r.factors.add({"anchored_bundle_tag",
                 "one tag corner in one camera against a pose in the odometry frame IR and "
                 "IR's world anchor (pixels; tags inside the sliding window)",
                 pose_keys, std::make_shared<AnchoredBundleTagFactor>()});
  r.factors.add({"imu_preintegration",
                 "Eq. 15: preintegrated IMU motion and bias random walk between keyframes "
                 "(pose, speed-bias) i and j (15-dof)",
                 pose_keys, std::make_shared<ImuPreintegrationFactor>()});
  r.factors.add({"stereo_reprojection",
                 "Eq. 16-17: a landmark (anchor bearing, inverse depth) seen in a camera of "
                 "another keyframe (normalized image error, whitened to pixels)",
                 pose_keys, std::make_shared<StereoReprojectionFactor>()});
  r.factors.add({"stereo_depth",
                 "Eq. 17 in the anchor keyframe: its right-camera observation of a landmark "
                 "(constrains the inverse depth through the extrinsics)",
                 pose_keys, std::make_shared<StereoDepthFactor>()});
  r.factors.add(
      {"tag_photometric_patch",
       "Case 4's photometric refinement: the pixels of one tag in one camera against "
       "the body's world pose and the tag's response (Huber per pixel inside)",
       {{"name", "group name (default: the type)"}, {"weight", "W | {policy: fixed, value: W}"}},
       std::make_shared<TagPhotometricPatchFactor>()});
  r.factors.add({"marginalization_prior",
                 "Eq. 14's prior {r_p, H_p}: the Schur complement of the states the window "
                 "marginalises, a linear residual on the states it keeps (any number and kinds)",
                 {{"name", "group name (default: the type)"},
                  {"weight", "W | {policy: fixed, value: W}"},
                  {"loss", "{type: huber|cauchy|tukey|trivial, scale: S}"}},
                 std::make_shared<MarginalizationPriorFactor>()});

  const std::vector<ConfigKeyDoc> no_scale = {};
  const std::vector<ConfigKeyDoc> with_scale = {
      {"scale", "residual norm where the loss bends (default 1)"}};
  r.losses.add({"trivial", "rho(s) = s, plain least squares", no_scale,
                [](const ConfigNode&) -> std::unique_ptr<ceres::LossFunction> {
                  return std::make_unique<ceres::TrivialLoss>();
                }});
  r.losses.add({"huber", "quadratic inside scale, linear outside", with_scale,
                scaled_loss<ceres::HuberLoss>()});
  r.losses.add({"cauchy", "rho(s) = b log(1 + s/b), b = scale^2", with_scale,
                scaled_loss<ceres::CauchyLoss>()});
  r.losses.add({"tukey", "biweight, constant beyond scale (redescending)", with_scale,
                scaled_loss<ceres::TukeyLoss>()});
  r.losses.add({"soft_l1", "rho(s) = 2 b (sqrt(1 + s/b) - 1)", with_scale,
                scaled_loss<ceres::SoftLOneLoss>()});

  r.weight_policies.add({"fixed",
                         "constant group weight omega (the paper: 0.1 SVIO, 0.9 ATM)",
                         {{"value", "the weight, 0 (the group off) to 1e6"}},
                         [](const ConfigNode& node) -> std::unique_ptr<WeightPolicy> {
                           return std::make_unique<FixedWeightPolicy>(fixed_weight(node["value"]));
                         }});
  r.weight_policies.add(
      {"covariance",
       "information from each measurement's covariance; group weight = scale",
       {{"scale", "group weight multiplying the covariance-whitened cost (default 1)"}},
       [](const ConfigNode& node) -> std::unique_ptr<WeightPolicy> {
         const double scale = node.get_or<double>("scale", 1.0);
         if (!(scale > 0.0)) node["scale"].fail("scale must be positive");
         return std::make_unique<CovarianceWeightPolicy>(scale);
       }});
  r.weight_policies.add(
      {"residual",
       "adaptive: variance component estimation from each group's chi-square between solves",
       {{"initial", "weight before the first solve (default 1)"},
        {"min", "lower bound (default 1e-3)"},
        {"max", "upper bound (default 1e6)"},
        {"rate", "damping in (0, 1]; 1 jumps to the estimate (default 0.5)"},
        {"min_redundancy", "group redundancy below which the weight is kept (default 10)"},
        {"covariance", "start from the measurements' covariances, not identity (default false)"}},
       [](const ConfigNode& node) -> std::unique_ptr<WeightPolicy> {
         ResidualWeightPolicy::Settings s;
         s.initial = node.get_or("initial", s.initial);
         s.min = node.get_or("min", s.min);
         s.max = node.get_or("max", s.max);
         s.rate = node.get_or("rate", s.rate);
         s.min_redundancy = node.get_or("min_redundancy", s.min_redundancy);
         s.covariance = node.get_or("covariance", s.covariance);
         if (!(s.min > 0.0) || !(s.max >= s.min)) node.fail("need 0 < min <= max");
         if (!(s.initial >= s.min && s.initial <= s.max))
           node["initial"].fail("outside [min, max]");
         if (!(s.rate > 0.0 && s.rate <= 1.0)) node["rate"].fail("must be in (0, 1]");
         return std::make_unique<ResidualWeightPolicy>(s);
       }});
}

std::unique_ptr<Registries> make_registries() {
  auto registries = std::make_unique<Registries>();
  register_builtins(*registries);
  return registries;
}

}  // namespace fmc
