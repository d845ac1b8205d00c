// Faults applied to a sensor stream as it is read and to a tag map (the
// plans they follow: fault_plan.cpp).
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
