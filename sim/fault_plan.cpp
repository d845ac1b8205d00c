// Fault plans: the `faults:` list of a simulator config or a --faults file,
// read with its ranges checked, and each fault described for the logs.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "core/error.hpp"
#include "sim/fault_injection.hpp"

namespace fmc {
namespace {

struct FaultTypeName {
  FaultType type;
  const char* name;
};
constexpr FaultTypeName kFaultTypes[] = {
    {FaultType::kFrameDrops, "frame_drops"},
    {FaultType::kDuplicateFrames, "duplicate_frames"},
    {FaultType::kOutOfOrderFrames, "out_of_order_frames"},
    {FaultType::kBlackout, "blackout"},
    {FaultType::kExposure, "exposure"},
    {FaultType::kMotionBlur, "motion_blur"},
    {FaultType::kBundleOcclusion, "bundle_occlusion"},
    {FaultType::kImuGap, "imu_gap"},
    {FaultType::kImuSpikes, "imu_spikes"},
    {FaultType::kImuSaturation, "imu_saturation"},
    {FaultType::kTimeOffset, "time_offset"},
    {FaultType::kTimeJitter, "time_jitter"},
    {FaultType::kUnmappedTag, "unmapped_tag"},
    {FaultType::kWrongTagId, "wrong_tag_id"},
    {FaultType::kMovedBundle, "moved_bundle"},
    {FaultType::kInstallationError, "installation_error"},
};

// The keys each type takes besides `type` (and, for stream faults, start_s
// and duration_s).
std::vector<std::string> type_keys(FaultType type) {
  switch (type) {
    case FaultType::kFrameDrops:
    case FaultType::kDuplicateFrames:
    case FaultType::kOutOfOrderFrames:
      return {"probability"};
    case FaultType::kBlackout:
    case FaultType::kImuGap:
      return {};
    case FaultType::kExposure:
      return {"gain"};
    case FaultType::kMotionBlur:
      return {"length_px"};
    case FaultType::kBundleOcclusion:
      return {"bundle"};
    case FaultType::kImuSpikes:
      return {"probability", "accel_mps2", "gyro_radps"};
    case FaultType::kImuSaturation:
      return {"accel_mps2", "gyro_radps"};
    case FaultType::kTimeOffset:
      return {"offset_s"};
    case FaultType::kTimeJitter:
      return {"sigma_s"};
    case FaultType::kUnmappedTag:
      return {"tag"};
    case FaultType::kWrongTagId:
      return {"tag", "as"};
    case FaultType::kMovedBundle:
      return {"bundle", "offset_m"};
    case FaultType::kInstallationError:
      return {"sigma_m", "sigma_rad"};
  }
  return {};
}

double read_in(const ConfigNode& node, const std::string& key, double low, double high,
               bool low_open) {
  const double value = node.get<double>(key);
  if (value < low || (low_open && value == low) || value > high) {
    std::ostringstream range;
    range << (low_open ? "(" : "[") << low << ", " << high << "]";
    node[key].fail("expected a value in " + range.str());
  }
  return value;
}

Fault read_fault(const ConfigNode& node) {
  node.expect_map();
  const std::string type_name = node.get<std::string>("type");
  Fault f;
  bool known = false;
  for (const auto& [type, name] : kFaultTypes) {
    if (type_name == name) {
      f.type = type;
      known = true;
    }
  }
  if (!known) {
    std::string names;
    for (const auto& entry : kFaultTypes)
      names += std::string(names.empty() ? "" : ", ") + entry.name;
    node["type"].fail("unknown fault type '" + type_name + "' (known: " + names + ")");
  }
  std::vector<std::string> keys = type_keys(f.type);
  keys.push_back("type");
  if (!is_map_fault(f.type)) {
    keys.push_back("start_s");
    keys.push_back("duration_s");
  }
  node.expect_keys(keys);
  f.where = node.location();
  if (!is_map_fault(f.type)) {
    f.start_s = read_in(node, "start_s", 0.0, 1e7, false);
    f.duration_s = read_in(node, "duration_s", 0.0, 1e7, true);
  }
  switch (f.type) {
    case FaultType::kFrameDrops:
    case FaultType::kDuplicateFrames:
    case FaultType::kOutOfOrderFrames:
      f.probability = read_in(node, "probability", 0.0, 1.0, true);
      break;
    case FaultType::kBlackout:
    case FaultType::kImuGap:
      break;
    case FaultType::kExposure:
      f.gain = read_in(node, "gain", 0.0, 100.0, true);
      break;
    case FaultType::kMotionBlur:
      f.length_px = read_in(node, "length_px", 2.0, 200.0, false);
      break;
    case FaultType::kBundleOcclusion:
      f.bundle = node.get<std::string>("bundle");
      break;
    case FaultType::kImuSpikes:
      f.probability = read_in(node, "probability", 0.0, 1.0, true);
      f.accel_mps2 = read_in(node, "accel_mps2", 0.0, 1e4, false);
      f.gyro_radps = read_in(node, "gyro_radps", 0.0, 1e3, false);
      break;
    case FaultType::kImuSaturation:
      f.accel_mps2 = read_in(node, "accel_mps2", 0.0, 1e4, true);
      f.gyro_radps = read_in(node, "gyro_radps", 0.0, 1e3, true);
      break;
    case FaultType::kTimeOffset:
      f.offset_s = read_in(node, "offset_s", -1.0, 1.0, false);
      break;
    case FaultType::kTimeJitter:
      f.sigma_s = read_in(node, "sigma_s", 0.0, 0.1, true);
      break;
    case FaultType::kUnmappedTag:
      f.tag = node.get<int>("tag");
      break;
    case FaultType::kWrongTagId:
      f.tag = node.get<int>("tag");
      f.as_tag = node.get<int>("as");
      if (f.tag == f.as_tag) node["as"].fail("the same tag as `tag`");
      break;
    case FaultType::kMovedBundle: {
      f.bundle = node.get<std::string>("bundle");
      const std::vector<double> offset = node["offset_m"].as_numbers(3);
      f.offset_m = Eigen::Vector3d(offset[0], offset[1], offset[2]);
      if (f.offset_m.norm() > 1e3) node["offset_m"].fail("more than 1 km");
      break;
    }
    case FaultType::kInstallationError:
      f.sigma_m = read_in(node, "sigma_m", 0.0, 10.0, false);
      f.sigma_rad = read_in(node, "sigma_rad", 0.0, 1.0, false);
      break;
  }
  return f;
}

}  // namespace

const char* to_string(FaultType type) {
  for (const auto& entry : kFaultTypes)
    if (entry.type == type) return entry.name;
  return "?";
}

bool is_map_fault(FaultType type) {
  return type == FaultType::kUnmappedTag || type == FaultType::kWrongTagId ||
         type == FaultType::kMovedBundle || type == FaultType::kInstallationError;
}

bool FaultPlan::has_stream_faults() const {
  return std::any_of(faults.begin(), faults.end(),
                     [](const Fault& f) { return !is_map_fault(f.type); });
}

FaultPlan read_fault_plan(const ConfigNode& list, unsigned long long seed) {
  FaultPlan plan;
  plan.seed = seed;
  if (list.is_null()) return plan;
  if (!list.is_sequence()) list.fail("expected a list of faults ({type: ..., ...} each)");
  for (const ConfigNode& entry : list.elements()) plan.faults.push_back(read_fault(entry));
  return plan;
}

FaultPlan read_fault_plan_file(const std::string& path, unsigned long long default_seed) {
  const ConfigNode root = ConfigNode::load_file(path);
  root.expect_map();
  root.expect_keys({"faults", "seed"});
  unsigned long long seed = default_seed;
  if (root.has("seed")) {
    const int given = root.get<int>("seed");
    if (given < 0) root["seed"].fail("expected a seed of 0 or more");
    seed = static_cast<unsigned long long>(given);
  }
  if (!root.has("faults")) root.fail("no faults: list");
  return read_fault_plan(root["faults"], seed);
}

std::string describe(const Fault& f) {
  std::ostringstream out;
  out << to_string(f.type);
  if (!is_map_fault(f.type)) out << " " << f.start_s << "-" << f.start_s + f.duration_s << " s";
  switch (f.type) {
    case FaultType::kFrameDrops:
    case FaultType::kDuplicateFrames:
    case FaultType::kOutOfOrderFrames:
      out << ", probability " << f.probability;
      break;
    case FaultType::kExposure:
      out << ", gain " << f.gain;
      break;
    case FaultType::kMotionBlur:
      out << ", " << f.length_px << " px";
      break;
    case FaultType::kBundleOcclusion:
      out << ", bundle " << f.bundle;
      break;
    case FaultType::kImuSpikes:
      out << ", probability " << f.probability << ", " << f.accel_mps2 << " m/s^2, " << f.gyro_radps
          << " rad/s";
      break;
    case FaultType::kImuSaturation:
      out << ", +-" << f.accel_mps2 << " m/s^2, +-" << f.gyro_radps << " rad/s";
      break;
    case FaultType::kTimeOffset:
      out << ", " << f.offset_s << " s";
      break;
    case FaultType::kTimeJitter:
      out << ", sigma " << f.sigma_s << " s";
      break;
    case FaultType::kUnmappedTag:
      out << ", tag " << f.tag;
      break;
    case FaultType::kWrongTagId:
      out << ", tag " << f.tag << " reads as " << f.as_tag;
      break;
    case FaultType::kMovedBundle:
      out << ", bundle " << f.bundle << " by [" << f.offset_m.transpose() << "] m";
      break;
    case FaultType::kInstallationError:
      out << ", sigma " << f.sigma_m << " m, " << f.sigma_rad << " rad";
      break;
    default:
      break;
  }
  return out.str();
}

}  // namespace fmc
