#include "sim/fault_injection.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "core/camera_model.hpp"
#include "core/error.hpp"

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

bool stereo_fault(FaultType type) {
  switch (type) {
    case FaultType::kImuGap:
    case FaultType::kImuSpikes:
    case FaultType::kImuSaturation:
      return false;
    default:
      return !is_map_fault(type);
  }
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

struct FaultInjectingStream::State {
  std::unique_ptr<SensorStream> inner;
  FaultPlan plan;
  FaultScene scene;
  std::vector<CameraModel> models;
  std::vector<std::mt19937_64> rng;  // one per fault: each draws only while active
  std::optional<TimeNs> t0;
  TimeNs horizon_ns = 0;  // the most a stamp moves (time_offset, time_jitter)
  // Events, after their faults, in stamp order (IMU before a frame of the
  // same stamp; equal keys keep their arrival order).
  std::multimap<std::pair<TimeNs, int>, SensorEvent> waiting;
  std::deque<SensorEvent> ready;
  std::optional<SensorEvent> held;  // out_of_order_frames: goes out after the next frame
  FaultCounts counts;
  bool inner_done = false;

  bool active(const Fault& f, TimeNs t) const {
    const double s = 1e-9 * static_cast<double>(t - *t0);
    return s >= f.start_s && s < f.start_s + f.duration_s;
  }
  bool coin(std::size_t k) {
    return std::uniform_real_distribution<double>(0.0, 1.0)(rng[k]) < plan.faults[k].probability;
  }
  Eigen::Vector3d unit_vector(std::size_t k) {
    std::normal_distribution<double> normal(0.0, 1.0);
    Eigen::Vector3d v(normal(rng[k]), normal(rng[k]), normal(rng[k]));
    return v.norm() > 0.0 ? Eigen::Vector3d(v.normalized()) : Eigen::Vector3d::UnitX();
  }

  void occlude(const Fault& f, StereoFrame* frame);
  bool imu_faults(ImuSample* sample);
  bool stereo_faults(StereoFrame* frame);
  void emit(SensorEvent event);
  void release(TimeNs up_to);
  void pull();
};

void FaultInjectingStream::State::occlude(const Fault& f, StereoFrame* frame) {
  const TagBundle* bundle = nullptr;
  for (const TagBundle& b : scene.world_tags->bundles)
    if (b.name == f.bundle) bundle = &b;
  if (bundle == nullptr || bundle->tags.empty()) return;
  // The bundle's extent in its plane: each tag's black square and its white
  // border (tag36h11: 8 of 10 cells are inside the border).
  double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
  for (const TagInBundle& tag : bundle->tags) {
    const double half = 0.5 * tag.size_m * 10.0 / 8.0;
    min_x = std::min(min_x, tag.T_bundle_tag.p.x() - half);
    max_x = std::max(max_x, tag.T_bundle_tag.p.x() + half);
    min_y = std::min(min_y, tag.T_bundle_tag.p.y() - half);
    max_y = std::max(max_y, tag.T_bundle_tag.p.y() + half);
  }
  // The cover: the left half, 1 cm in front of the tags; its outline is
  // sampled along each side so that lens distortion bends it as the tags.
  const double mid_x = 0.5 * (min_x + max_x);
  const Eigen::Vector3d corners[4] = {
      {min_x, min_y, 0.01}, {mid_x, min_y, 0.01}, {mid_x, max_y, 0.01}, {min_x, max_y, 0.01}};
  cv::Mat* images[2] = {&frame->left, &frame->right};
  for (int c = 0; c < 2; ++c) {
    const CameraCalibration& camera = scene.cameras.cameras[static_cast<std::size_t>(c)];
    const TimeNs t_imu =
        frame->t + static_cast<TimeNs>(std::llround(camera.timeshift_cam_imu_s * 1e9));
    Pose T_world_imu;
    if (!interpolate_at(scene.T_world_imu, t_imu, &T_world_imu)) continue;
    const Pose T_cam_bundle = camera.T_cam_imu * T_world_imu.inverse() * bundle->T_world_bundle;
    // Seen from the front only (the camera on the tags' side of their plane).
    if ((T_cam_bundle.inverse().p).z() <= 0.0) continue;
    std::vector<cv::Point> outline;
    bool visible = true;
    constexpr int kSamples = 8;
    for (int side = 0; side < 4 && visible; ++side) {
      for (int k = 0; k < kSamples; ++k) {
        const double s = static_cast<double>(k) / kSamples;
        const Eigen::Vector3d p_bundle = (1.0 - s) * corners[side] + s * corners[(side + 1) % 4];
        const Eigen::Vector3d p_cam = T_cam_bundle * p_bundle;
        const auto pixel =
            p_cam.z() > 0.05 ? models[static_cast<std::size_t>(c)].project(p_cam) : std::nullopt;
        if (!pixel || !pixel->allFinite() || pixel->cwiseAbs().maxCoeff() > 1e5) {
          visible = false;
          break;
        }
        outline.emplace_back(static_cast<int>(std::lround(pixel->x())),
                             static_cast<int>(std::lround(pixel->y())));
      }
    }
    if (!visible) continue;
    const cv::Rect image_rect(0, 0, images[c]->cols, images[c]->rows);
    if ((cv::boundingRect(outline) & image_rect).area() == 0) continue;
    cv::Mat covered = images[c]->clone();
    cv::fillPoly(covered, std::vector<std::vector<cv::Point>>{outline}, cv::Scalar(90));
    *images[c] = covered;
    ++counts.frames_occluded;
  }
}

bool FaultInjectingStream::State::imu_faults(ImuSample* sample) {
  for (std::size_t k = 0; k < plan.faults.size(); ++k) {
    const Fault& f = plan.faults[k];
    if (!active(f, sample->t)) continue;
    if (f.type == FaultType::kImuGap) {
      ++counts.imu_dropped;
      return false;
    }
    if (f.type == FaultType::kImuSpikes && coin(k)) {
      sample->accel += f.accel_mps2 * unit_vector(k);
      sample->gyro += f.gyro_radps * unit_vector(k);
      ++counts.imu_spiked;
    } else if (f.type == FaultType::kImuSaturation) {
      const ImuSample before = *sample;
      sample->accel = sample->accel.cwiseMax(-f.accel_mps2).cwiseMin(f.accel_mps2);
      sample->gyro = sample->gyro.cwiseMax(-f.gyro_radps).cwiseMin(f.gyro_radps);
      if (sample->accel != before.accel || sample->gyro != before.gyro) ++counts.imu_clipped;
    }
  }
  return true;
}

bool FaultInjectingStream::State::stereo_faults(StereoFrame* frame) {
  const TimeNs t = frame->t;  // faults act on the frame's own stamp
  bool altered = false, retimed = false;
  for (std::size_t k = 0; k < plan.faults.size(); ++k) {
    const Fault& f = plan.faults[k];
    if (!stereo_fault(f.type) || !active(f, t)) continue;
    switch (f.type) {
      case FaultType::kFrameDrops:
        if (coin(k)) {
          ++counts.frames_dropped;
          return false;
        }
        break;
      case FaultType::kBlackout:
        frame->left = cv::Mat::zeros(frame->left.size(), frame->left.type());
        frame->right = cv::Mat::zeros(frame->right.size(), frame->right.type());
        altered = true;
        break;
      case FaultType::kExposure:
        for (cv::Mat* image : {&frame->left, &frame->right}) {
          cv::Mat scaled;
          image->convertTo(scaled, image->type(), f.gain);  // saturating
          *image = scaled;
        }
        altered = true;
        break;
      case FaultType::kMotionBlur: {
        const int length = static_cast<int>(std::lround(f.length_px));
        for (cv::Mat* image : {&frame->left, &frame->right}) {
          cv::Mat blurred;
          cv::blur(*image, blurred, cv::Size(length, 1));
          *image = blurred;
        }
        altered = true;
        break;
      }
      case FaultType::kBundleOcclusion:
        occlude(f, frame);
        break;
      case FaultType::kTimeOffset:
        frame->t += static_cast<TimeNs>(std::llround(f.offset_s * 1e9));
        retimed = true;
        break;
      case FaultType::kTimeJitter: {
        const double jitter = std::clamp(std::normal_distribution<double>(0.0, f.sigma_s)(rng[k]),
                                         -3.0 * f.sigma_s, 3.0 * f.sigma_s);
        frame->t += static_cast<TimeNs>(std::llround(jitter * 1e9));
        retimed = true;
        break;
      }
      default:  // duplicate_frames and out_of_order_frames act on delivery (emit)
        break;
    }
  }
  counts.frames_altered += altered;
  counts.frames_retimed += retimed;
  return true;
}

void FaultInjectingStream::State::emit(SensorEvent event) {
  if (event.kind != SensorEvent::Kind::kStereo) {
    ready.push_back(std::move(event));
    return;
  }
  if (held) {
    ready.push_back(std::move(event));
    ready.push_back(std::move(*held));
    held.reset();
    return;
  }
  bool duplicate = false;
  for (std::size_t k = 0; k < plan.faults.size(); ++k) {
    const Fault& f = plan.faults[k];
    if (!active(f, event.t())) continue;
    if (f.type == FaultType::kOutOfOrderFrames && !held && coin(k)) {
      ++counts.frames_reordered;
      held = std::move(event);
      return;
    }
    if (f.type == FaultType::kDuplicateFrames && coin(k)) duplicate = true;
  }
  if (duplicate) {
    ++counts.frames_duplicated;
    ready.push_back(event);
  }
  ready.push_back(std::move(event));
}

void FaultInjectingStream::State::release(TimeNs up_to) {
  while (!waiting.empty() && waiting.begin()->first.first <= up_to) {
    emit(std::move(waiting.begin()->second));
    waiting.erase(waiting.begin());
  }
}

void FaultInjectingStream::State::pull() {
  std::optional<SensorEvent> event = inner->next();
  if (!event) {
    inner_done = true;
    release(std::numeric_limits<TimeNs>::max());
    if (held) {
      ready.push_back(std::move(*held));
      held.reset();
    }
    return;
  }
  if (!t0) t0 = event->t();
  const TimeNs arrived = event->t();
  // Other sensors' readings pass unchanged (no fault class acts on them).
  const bool kept = event->kind == SensorEvent::Kind::kImu      ? imu_faults(&event->imu)
                    : event->kind == SensorEvent::Kind::kStereo ? stereo_faults(&event->stereo)
                                                                : true;
  if (kept) {
    // At equal stamps: the IMU, then readings, then the frame (as read).
    const int order = event->kind == SensorEvent::Kind::kImu           ? 0
                      : event->kind == SensorEvent::Kind::kMeasurement ? 1
                                                                       : 2;
    waiting.emplace(std::make_pair(event->t(), order), std::move(*event));
  }
  release(arrived - horizon_ns);
}

FaultInjectingStream::FaultInjectingStream(std::unique_ptr<SensorStream> inner, FaultPlan plan,
                                           FaultScene scene)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.inner = std::move(inner);
  s.plan = std::move(plan);
  s.scene = std::move(scene);
  std::seed_seq seeds{static_cast<unsigned>(s.plan.seed), static_cast<unsigned>(s.plan.seed >> 32)};
  std::mt19937_64 seeder(seeds);
  for (const Fault& f : s.plan.faults) {
    s.rng.emplace_back(seeder());
    if (f.type == FaultType::kTimeOffset)
      s.horizon_ns += static_cast<TimeNs>(std::ceil(std::abs(f.offset_s) * 1e9));
    if (f.type == FaultType::kTimeJitter)
      s.horizon_ns += static_cast<TimeNs>(std::ceil(3.0 * f.sigma_s * 1e9));
    if (f.type != FaultType::kBundleOcclusion) continue;
    const FaultScene& known = s.scene;
    if (known.cameras.cameras.size() < 2 || known.T_world_imu.empty() || !known.world_tags)
      throw InputError(f.where +
                       ": bundle_occlusion needs the flight's ground truth and a tag map (to "
                       "find the bundle in the images); this input has " +
                       (known.T_world_imu.empty() ? "no ground truth" : "no tag map"));
    bool found = false;
    for (const TagBundle& b : known.world_tags->bundles) found |= b.name == f.bundle;
    if (!found) throw InputError(f.where + ": bundle '" + f.bundle + "' is not in the tag map");
  }
  for (const CameraCalibration& c : s.scene.cameras.cameras) s.models.emplace_back(c);
}

FaultInjectingStream::~FaultInjectingStream() = default;

std::optional<SensorEvent> FaultInjectingStream::next() {
  State& s = *state_;
  while (s.ready.empty() && !s.inner_done) s.pull();
  if (s.ready.empty()) return std::nullopt;
  SensorEvent event = std::move(s.ready.front());
  s.ready.pop_front();
  return event;
}

std::size_t FaultInjectingStream::stereo_frames() const { return state_->inner->stereo_frames(); }

std::string FaultInjectingStream::name() const { return state_->inner->name() + " (with faults)"; }

const FaultCounts& FaultInjectingStream::counts() const { return state_->counts; }

TagMap apply_map_faults(const TagMap& map, const FaultPlan& plan) {
  TagMap out = map;
  std::seed_seq seeds{static_cast<unsigned>(plan.seed), static_cast<unsigned>(plan.seed >> 32), 7u};
  std::mt19937_64 rng(seeds);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto find_tag = [&](const Fault& f, int id, std::size_t* b, std::size_t* t) {
    if (!out.find(id, b, t))
      throw InputError(f.where + ": tag " + std::to_string(id) + " is not in the tag map");
  };
  for (const Fault& f : plan.faults) {
    switch (f.type) {
      case FaultType::kUnmappedTag: {
        std::size_t b = 0, t = 0;
        find_tag(f, f.tag, &b, &t);
        auto& tags = out.bundles[b].tags;
        tags.erase(tags.begin() + static_cast<std::ptrdiff_t>(t));
        break;
      }
      case FaultType::kWrongTagId: {
        // Tag `tag` printed with `as`'s id reads as `as`, mapped where `as`
        // is: in the map, `tag` takes `as`'s place (and keeps its own id).
        std::size_t b = 0, t = 0, as_b = 0, as_t = 0;
        find_tag(f, f.tag, &b, &t);
        find_tag(f, f.as_tag, &as_b, &as_t);
        TagInBundle moved = out.bundles[as_b].tags[as_t];
        moved.id = f.tag;
        auto& tags = out.bundles[b].tags;
        tags.erase(tags.begin() + static_cast<std::ptrdiff_t>(t));
        out.bundles[as_b].tags.push_back(moved);
        break;
      }
      case FaultType::kMovedBundle: {
        bool found = false;
        for (TagBundle& bundle : out.bundles) {
          if (bundle.name != f.bundle) continue;
          bundle.T_world_bundle.p -= f.offset_m;  // the world's bundle moved by +offset
          found = true;
        }
        if (!found) throw InputError(f.where + ": bundle '" + f.bundle + "' is not in the tag map");
        break;
      }
      case FaultType::kInstallationError:
        for (TagBundle& bundle : out.bundles) {
          const Eigen::Vector3d dp(normal(rng), normal(rng), normal(rng));
          const Eigen::Vector3d dtheta(normal(rng), normal(rng), normal(rng));
          bundle.T_world_bundle.p += f.sigma_m * dp;
          const Eigen::Vector3d rotation = f.sigma_rad * dtheta;
          if (rotation.norm() > 0.0)
            bundle.T_world_bundle.q =
                (bundle.T_world_bundle.q *
                 Eigen::Quaterniond(Eigen::AngleAxisd(rotation.norm(), rotation.normalized())))
                    .normalized();
        }
        break;
      default:
        break;
    }
  }
  return out;
}

}  // namespace fmc
