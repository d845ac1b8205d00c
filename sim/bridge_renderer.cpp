// One file over the layout's 500 lines, with one frame function over its 120:
// split, the renderer runs slower (docs/decisions/renderer_in_one_unit.md).
#include "sim/bridge_renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <numeric>

#include "core/error.hpp"
#include "sim/ray_box.hpp"

namespace fmc {
namespace {

constexpr int kTile = 16;
constexpr int kMaxTagSamples = 16;  // per axis
// Hard steps of the shading inside one surface alias as the primitives' edges
// would, if sampled at pixel centres only. Aliased, a shadow border moved by up
// to half a pixel between the two cameras: left-right matches at its corners
// 0.5-1 px off, stereo depths of far points 2-50x too near (stereo_truth,
// sunny Zigzag at 10 m). The grass/gravel border and the darker ambient under
// the deck are blended over the ray footprint instead; a pixel on a shadow
// border (kRegionLit differs from a neighbour's) is sampled for shadow on a
// grid over its footprint on the surface.
constexpr int kRegionLit = 1;

// 0 below -half, 1 above +half, linear between: a step box-filtered over
// a width of 2 half.
double ramp(double x, double half) { return std::clamp(0.5 + 0.5 * x / half, 0.0, 1.0); }
constexpr double kInfinity = std::numeric_limits<double>::infinity();

// ---- band-limited value noise ---------------------------------------------

double hash3(long x, long y, long z, unsigned long long seed) {
  unsigned long long h = seed * 0x9E3779B97F4A7C15ull;
  h ^= static_cast<unsigned long long>(x) * 0xC2B2AE3D27D4EB4Full;
  h = (h ^ (h >> 31)) * 0x165667B19E3779F9ull;
  h ^= static_cast<unsigned long long>(y) * 0x27D4EB2F165667C5ull;
  h = (h ^ (h >> 29)) * 0x94D049BB133111EBull;
  h ^= static_cast<unsigned long long>(z) * 0x9E3779B185EBCA87ull;
  h = (h ^ (h >> 32)) * 0xD6E8FEB86659FD93ull;
  h ^= h >> 32;
  return static_cast<double>(h & 0xFFFFFFull) / static_cast<double>(0xFFFFFF) * 2.0 -
         1.0;  // [-1, 1]
}

float fade(float t) { return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f); }

// Value noise on periodic lattices of seeded random values (table lookups
// instead of hashing: texture noise is the renderer's hottest code). Planar
// surfaces (the ground, box faces, water) use the 2D lattice in their own
// plane, half the lookups of the 3D one that foliage needs.
class NoiseLattice {
 public:
  static constexpr int kSize3 = 64, kSize2 = 256;
  explicit NoiseLattice(unsigned long long seed)
      : values3_(kSize3 * kSize3 * kSize3), values2_(kSize2 * kSize2) {
    for (std::size_t i = 0; i < values3_.size(); ++i)
      values3_[i] = static_cast<float>(hash3(static_cast<long>(i), 0, 0, seed));
    for (std::size_t i = 0; i < values2_.size(); ++i)
      values2_[i] = static_cast<float>(hash3(static_cast<long>(i), 1, 0, seed));
  }
  float at(float px, float py, float pz) const {
    const float fx = std::floor(px), fy = std::floor(py), fz = std::floor(pz);
    const int x = static_cast<int>(fx) & (kSize3 - 1), y = static_cast<int>(fy) & (kSize3 - 1),
              z = static_cast<int>(fz) & (kSize3 - 1);
    const int x1 = (x + 1) & (kSize3 - 1), y1 = (y + 1) & (kSize3 - 1), z1 = (z + 1) & (kSize3 - 1);
    const float u = fade(px - fx), v = fade(py - fy), w = fade(pz - fz);
    const auto value = [&](int a, int b, int c) {
      return values3_[static_cast<std::size_t>((c * kSize3 + b) * kSize3 + a)];
    };
    const float c00 = lerp(value(x, y, z), value(x1, y, z), u),
                c10 = lerp(value(x, y1, z), value(x1, y1, z), u);
    const float c01 = lerp(value(x, y, z1), value(x1, y, z1), u),
                c11 = lerp(value(x, y1, z1), value(x1, y1, z1), u);
    return lerp(lerp(c00, c10, v), lerp(c01, c11, v), w);
  }
  float at(float px, float py) const {
    const float fx = std::floor(px), fy = std::floor(py);
    const int x = static_cast<int>(fx) & (kSize2 - 1), y = static_cast<int>(fy) & (kSize2 - 1);
    const int x1 = (x + 1) & (kSize2 - 1), y1 = (y + 1) & (kSize2 - 1);
    const float u = fade(px - fx), v = fade(py - fy);
    const auto value = [&](int a, int b) {
      return values2_[static_cast<std::size_t>(b * kSize2 + a)];
    };
    return lerp(lerp(value(x, y), value(x1, y), u), lerp(value(x, y1), value(x1, y1), u), v);
  }

 private:
  static float lerp(float a, float b, float t) { return a + (b - a) * t; }
  std::vector<float> values3_, values2_;
};

// Built when the library loads: a function-local static would cost a guard
// check on every one of the renderer's hottest calls.
const NoiseLattice kLattice(0x5EEDull);

// Each seed offsets the lattice, so materials and octaves decorrelate.
float seed_offset(unsigned long long seed) { return static_cast<float>(seed % 1024) * 17.31f; }

[[gnu::always_inline]] inline float value_noise(const Eigen::Vector3f& p, unsigned long long seed) {
  const float o = seed_offset(seed);
  return kLattice.at(p.x() + o, p.y() + 0.61f * o, p.z() + 0.37f * o);
}
[[gnu::always_inline]] inline float value_noise(const Eigen::Vector2f& p, unsigned long long seed) {
  const float o = seed_offset(seed);
  return kLattice.at(p.x() + o, p.y() + 0.61f * o);
}

// Fractal noise with octaves of frequency f0 * 2^k; an octave is faded out as
// its wavelength approaches the ray footprint (no aliasing inside surfaces).
template <typename Point>
[[gnu::always_inline]] inline double fbm(const Point& p, double f0, int octaves, double footprint,
                                         unsigned long long seed) {
  float sum = 0.0f, amplitude = 0.5f, frequency = static_cast<float>(f0);
  const float fp = static_cast<float>(footprint);
  for (int k = 0; k < octaves; ++k) {
    const float nyquist = frequency * fp;  // cycles per footprint
    if (nyquist > 0.5f) break;
    const float keep = std::min(1.0f, (0.5f - nyquist) * 4.0f);
    sum += keep * amplitude *
           value_noise(Point(p * frequency), seed + static_cast<unsigned long long>(k));
    amplitude *= 0.5f;
    frequency *= 2.0f;
  }
  return sum;
}

// The two coordinates in the plane of an axis-aligned face with this normal.
Eigen::Vector2f in_plane(const Eigen::Vector3d& p, const Eigen::Vector3d& normal) {
  const Eigen::Vector3f q = p.cast<float>();
  if (std::abs(normal.x()) > 0.5) return {q.y(), q.z()};
  if (std::abs(normal.y()) > 0.5) return {q.x(), q.z()};
  return {q.x(), q.y()};
}

// Standard normal quantiles at 2^16 evenly spaced probabilities: sensor noise
// draws one by a hash of (seed, pixel), so pixels are independent of the order
// (and the thread) they are rendered in.
const std::vector<float>& gaussian_table() {
  static const std::vector<float> table = [] {
    constexpr int kN = 1 << 16;
    std::vector<float> t(kN);
    for (int i = 0; i < kN; ++i) {
      // Inverse of the normal CDF by Newton on erfc (converges in a few steps).
      const double p = (i + 0.5) / kN;
      double x = 0.0;
      for (int it = 0; it < 60; ++it) {
        const double cdf = 0.5 * std::erfc(-x / std::sqrt(2.0));
        const double pdf = std::exp(-0.5 * x * x) / std::sqrt(2.0 * M_PI);
        const double step = (cdf - p) / std::max(pdf, 1e-300);
        x -= std::clamp(step, -1.0, 1.0);
        if (std::abs(step) < 1e-12) break;
      }
      t[static_cast<std::size_t>(i)] = static_cast<float>(x);
    }
    return t;
  }();
  return table;
}

unsigned long long splitmix64(unsigned long long x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A thin dark line of `width` at every multiple of `period` along s, with its
// contrast reduced when the footprint is wider than the line.
[[gnu::always_inline]] inline double line_pattern(double s, double period, double width,
                                                  double footprint) {
  // nearbyint: one SSE4.1 instruction where round is a libm call; the
  // distance to the nearest integer is the same at ties (0.5 either way).
  const double d = std::abs(s / period - std::nearbyint(s / period)) * period;
  const double blur = std::max(width, footprint);
  const double coverage = std::clamp(1.0 - (d - 0.5 * width) / blur, 0.0, 1.0);
  return coverage * std::min(1.0, width / blur);
}

// Surfaces further than this are drawn as sky (and are no surface to the ray cast).
constexpr double kSkyBeyondM = 400.0;
double sky_radiance(bool sunny) { return sunny ? 1.25 : 0.95; }
// The ground's grass and gravel patches: fbm's lowest frequency (cycles per m).
constexpr double kPatchFrequency = 0.08;

// ---- intersections ----------------------------------------------------------

[[gnu::always_inline]] inline bool hit_box(const BoxPrimitive& b, const Eigen::Vector3d& o,
                                           const Eigen::Vector3d& inv_d, double t_max) {
  const double lo[3] = {b.min.x() - o.x(), b.min.y() - o.y(), b.min.z() - o.z()};
  const double hi[3] = {b.max.x() - o.x(), b.max.y() - o.y(), b.max.z() - o.z()};
  double t, sign;
  int axis;
  return ray_enters_box(lo, hi, inv_d, t_max, &t, &axis, &sign);
}

// The ray's entry into a sphere from the origin's terms: oc = origin -
// centre and c = |oc|^2 - radius^2 (the renderer forms them once per frame).
[[gnu::always_inline]] inline bool ray_enters_sphere(const Eigen::Vector3d& oc, double c,
                                                     const Eigen::Vector3d& d, double t_max,
                                                     double* t_hit) {
  const double b = oc.dot(d);
  const double disc = b * b - c;
  if (disc < 0.0) return false;
  const double t = -b - std::sqrt(disc);
  if (t <= 1e-6 || t >= t_max) return false;
  *t_hit = t;
  return true;
}

bool hit_sphere(const SpherePrimitive& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                double t_max, double* t_hit) {
  const Eigen::Vector3d oc = o - s.centre;
  return ray_enters_sphere(oc, oc.squaredNorm() - s.radius * s.radius, d, t_max, t_hit);
}

}  // namespace

// The scene seen from one camera centre: what the ray tests need that does
// not depend on the ray, formed once per image instead of once per ray (the
// same doubles, so the same pixels).
struct BridgeRenderer::FrameGeometry {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  std::vector<std::array<double, 6>> boxes;  // min - origin, max - origin
  struct Sphere {
    Eigen::Vector3d centre_to_origin;  // origin - centre
    double c = 0.0;                    // |origin - centre|^2 - radius^2
  };
  std::vector<Sphere> spheres;
  std::vector<double> quad_distances;  // normal . (centre - origin)

  void build(const BridgeWorld& world, const std::vector<Eigen::Matrix3d>& quad_rotations,
             const Eigen::Vector3d& o) {
    origin = o;
    boxes.clear();
    for (const auto& b : world.boxes) {
      boxes.push_back({b.min.x() - o.x(), b.min.y() - o.y(), b.min.z() - o.z(), b.max.x() - o.x(),
                       b.max.y() - o.y(), b.max.z() - o.z()});
    }
    spheres.clear();
    for (const auto& s : world.spheres) {
      const Eigen::Vector3d oc = o - s.centre;
      spheres.push_back({oc, oc.squaredNorm() - s.radius * s.radius});
    }
    quad_distances.clear();
    for (std::size_t k = 0; k < world.quads.size(); ++k) {
      const Eigen::Vector3d n = quad_rotations[k].col(2);
      quad_distances.push_back(n.dot(world.quads[k].T_world_quad.p - o));
    }
  }
};

// A tile's candidate primitives (ascending, so boxes, then spheres, then quads).
struct BridgeRenderer::Candidates {
  const int *boxes_begin = nullptr, *spheres_begin = nullptr, *quads_begin = nullptr,
            *end = nullptr;
  Candidates() = default;
  Candidates(const std::vector<int>& sorted, int n_boxes, int n_spheres) {
    boxes_begin = sorted.data();
    end = sorted.data() + sorted.size();
    spheres_begin = std::lower_bound(boxes_begin, end, n_boxes);
    quads_begin = std::lower_bound(spheres_begin, end, n_boxes + n_spheres);
  }
};

struct BridgeRenderer::Scratch {
  std::vector<std::vector<int>> tiles;  // candidate primitives per tile
  std::vector<Candidates> tile_candidates;
  FrameGeometry frame;
  std::vector<float> value;           // radiance of each pixel's centre sample
  std::vector<int> hit_id;            // primitive seen at each pixel centre
  std::vector<unsigned char> region;  // kRegionLit when it is sunlit
  std::vector<unsigned char> edges;   // edge kinds of the row being finished (pass 2)
  std::vector<double> sun_cosine;     // of each pixel centre's ray (sunny glare)
};

struct BridgeRenderer::Hit {
  double t = kInfinity;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  Material material = Material::kGround;
  int primitive = -1;  // -1 sky, -2 ground plane
  Eigen::Vector2d quad_xy = Eigen::Vector2d::Zero();
  int bundle = -1;
};

RenderSettings read_render_settings(const ConfigNode& n) {
  n.expect_keys({"lighting", "sun_direction", "exposure", "gain_dn_per_electron", "read_noise_dn",
                 "noise", "edge_samples", "tag_samples", "glare", "antialias_shading"});
  RenderSettings s;
  s.lighting = n.get_or<std::string>("lighting", s.lighting);
  if (s.lighting != "sunny" && s.lighting != "cloudy")
    n["lighting"].fail("expected sunny or cloudy");
  if (const auto d = n.find("sun_direction")) {
    const auto v = d->as_numbers(3);
    s.sun_direction = Eigen::Vector3d(v[0], v[1], v[2]).normalized();
    if (s.sun_direction.z() <= 0.0) d->fail("the sun must be above the horizon (z > 0)");
  }
  s.exposure = n.get_or("exposure", s.exposure);
  s.gain_dn_per_electron = n.get_or("gain_dn_per_electron", s.gain_dn_per_electron);
  s.read_noise_dn = n.get_or("read_noise_dn", s.read_noise_dn);
  s.noise = n.get_or("noise", s.noise);
  s.edge_samples = n.get_or("edge_samples", s.edge_samples);
  s.tag_samples = n.get_or("tag_samples", s.tag_samples);
  s.glare = n.get_or("glare", s.glare);
  s.antialias_shading = n.get_or("antialias_shading", s.antialias_shading);
  if (s.glare < 0.0) n["glare"].fail("must be zero or positive");
  if (s.edge_samples < 1 || s.edge_samples > 8) n["edge_samples"].fail("expected 1 to 8");
  if (s.tag_samples < 1 || s.tag_samples > kMaxTagSamples)
    n["tag_samples"].fail("expected 1 to " + std::to_string(kMaxTagSamples));
  return s;
}

BridgeRenderer::BridgeRenderer(const BridgeWorld& world, RenderSettings settings)
    : world_(world), settings_(std::move(settings)), sunny_(settings_.lighting == "sunny") {
  int max_id = -1;
  for (const auto& b : world_.true_tags.bundles) {
    for (const auto& t : b.tags) max_id = std::max(max_id, t.id);
  }
  for (int id = 0; id <= max_id; ++id) tag_patterns_.push_back(tag36h11_pattern(id));
  for (const auto& q : world_.quads) quad_rotations_.push_back(q.T_world_quad.q.toRotationMatrix());
  inverse_sun_ = settings_.sun_direction.cwiseInverse();
  const Eigen::Vector3d& sun = settings_.sun_direction;
  sun_shift_ = Eigen::Vector2d(sun.x() / sun.z(), sun.y() / sun.z());
  build_shadow_grid();
}

BridgeRenderer::~BridgeRenderer() = default;

struct BridgeRenderer::RayTable {
  int width = 0, height = 0;
  std::vector<Eigen::Vector2d> normalized;  // (width + 2) x (height + 2)
};

std::shared_ptr<const BridgeRenderer::RayTable> BridgeRenderer::ray_table(
    const CameraModel& camera) const {
  // Key: the pixel -> normalized map at a few probe pixels identifies the model.
  std::vector<double> key = {static_cast<double>(camera.width()),
                             static_cast<double>(camera.height())};
  for (const auto& probe : {Eigen::Vector2d(0, 0), Eigen::Vector2d(camera.width(), camera.height()),
                            Eigen::Vector2d(0.5 * camera.width(), 0.25 * camera.height())}) {
    const Eigen::Vector2d n = camera.undistort(camera.from_pixel(probe));
    key.push_back(n.x());
    key.push_back(n.y());
  }
  const std::lock_guard<std::mutex> lock(tables_mutex_);
  for (const auto& [k, table] : tables_) {
    if (k == key) return table;
  }
  auto table = std::make_shared<RayTable>();
  table->width = camera.width();
  table->height = camera.height();
  const int TW = table->width + 2, TH = table->height + 2;
  table->normalized.resize(static_cast<std::size_t>(TW * TH));
  for (int v = -1; v <= table->height; ++v) {
    for (int u = -1; u <= table->width; ++u) {
      table->normalized[static_cast<std::size_t>((v + 1) * TW + (u + 1))] =
          camera.undistort(camera.from_pixel({u, v}));
    }
  }
  tables_.emplace_back(key, table);
  return table;
}

double BridgeRenderer::tag_albedo(int bundle, double x, double y) const {
  constexpr double kWhite = 0.85, kBlack = 0.04;
  for (const auto& tag : world_.true_tags.bundles[static_cast<std::size_t>(bundle)].tags) {
    // tag36h11: the black square (size) spans 8 of the 10 cells.
    const TagPattern& pattern = tag_patterns_[static_cast<std::size_t>(tag.id)];
    const int cells = pattern.cells;
    const double cell = tag.size_m / (cells - 2);
    const double lx = x - tag.T_bundle_tag.p.x(), ly = y - tag.T_bundle_tag.p.y();
    const double half = 0.5 * cells * cell;
    if (std::abs(lx) >= half || std::abs(ly) >= half) continue;
    const int col = std::clamp(static_cast<int>(std::floor((lx + half) / cell)), 0, cells - 1);
    const int row = std::clamp(static_cast<int>(std::floor((half - ly) / cell)), 0, cells - 1);
    return pattern.is_white(row, col) ? kWhite : kBlack;
  }
  return kWhite;
}

void BridgeRenderer::build_shadow_grid() {
  const Eigen::Vector2d& shift = sun_shift_;
  // Projection along the sun onto z = 0 of an AABB: its footprint swept by -shift * z.
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> regions;
  const auto region_of = [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    Eigen::Vector2d low = Eigen::Vector2d::Constant(kInfinity), high = -low;
    for (const double z : {lo.z(), hi.z()}) {
      for (const Eigen::Vector2d& corner :
           {Eigen::Vector2d(lo.head<2>()), Eigen::Vector2d(hi.head<2>())}) {
        const Eigen::Vector2d projected = corner - shift * z;
        low = low.cwiseMin(projected);
        high = high.cwiseMax(projected);
      }
    }
    return std::make_pair(low, high);
  };
  for (const auto& b : world_.boxes) regions.push_back(region_of(b.min, b.max));
  for (const auto& sp : world_.spheres) {
    const Eigen::Vector3d r = Eigen::Vector3d::Constant(sp.radius);
    regions.push_back(region_of(sp.centre - r, sp.centre + r));
  }
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(kInfinity), hi = -lo;
  for (const auto& [a, b] : regions) {
    lo = lo.cwiseMin(a);
    hi = hi.cwiseMax(b);
  }
  grid_origin_ = lo;
  grid_nx_ = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) / kShadowCellM)) + 1);
  grid_ny_ = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) / kShadowCellM)) + 1);
  shadow_grid_.assign(static_cast<std::size_t>(grid_nx_ * grid_ny_), {});
  for (std::size_t k = 0; k < regions.size(); ++k) {
    if (k < world_.boxes.size() && world_.boxes[k].material == Material::kWater)
      continue;  // casts no shadow
    const auto& [a, b] = regions[k];
    const int x0 = static_cast<int>((a.x() - lo.x()) / kShadowCellM),
              x1 = static_cast<int>((b.x() - lo.x()) / kShadowCellM);
    const int y0 = static_cast<int>((a.y() - lo.y()) / kShadowCellM),
              y1 = static_cast<int>((b.y() - lo.y()) / kShadowCellM);
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x)
        shadow_grid_[static_cast<std::size_t>(y * grid_nx_ + x)].push_back(static_cast<int>(k));
    }
  }
  // Widest occluders first (the deck over girders over piers): a point in
  // shadow is found so after fewer tests; the answer does not depend on order.
  const auto cover = [&](int k) {
    const std::size_t i = static_cast<std::size_t>(k);
    if (i < world_.boxes.size()) {
      const Eigen::Vector3d size = world_.boxes[i].max - world_.boxes[i].min;
      return size.x() * size.y();
    }
    const double r = world_.spheres[i - world_.boxes.size()].radius;
    return M_PI * r * r;
  };
  for (auto& cell : shadow_grid_) {
    std::stable_sort(cell.begin(), cell.end(), [&](int a, int b) { return cover(a) > cover(b); });
  }
}

bool BridgeRenderer::in_shadow(const Eigen::Vector3d& point) const {
  const Eigen::Vector3d& sun = settings_.sun_direction;
  const Eigen::Vector2d q = point.head<2>() - point.z() * sun_shift_;
  const int x = static_cast<int>(std::floor((q.x() - grid_origin_.x()) / kShadowCellM));
  const int y = static_cast<int>(std::floor((q.y() - grid_origin_.y()) / kShadowCellM));
  if (x < 0 || y < 0 || x >= grid_nx_ || y >= grid_ny_) return false;
  const Eigen::Vector3d& inv = inverse_sun_;
  double t;
  const std::size_t n_boxes = world_.boxes.size();
  for (const int k : shadow_grid_[static_cast<std::size_t>(y * grid_nx_ + x)]) {
    if (static_cast<std::size_t>(k) < n_boxes) {
      if (hit_box(world_.boxes[static_cast<std::size_t>(k)], point, inv, 500.0)) return true;
    } else if (hit_sphere(world_.spheres[static_cast<std::size_t>(k) - n_boxes], point, sun, 500.0,
                          &t)) {
      return true;
    }
  }
  return false;
}

BridgeRenderer::Hit BridgeRenderer::first_hit(const FrameGeometry& frame, const Ray& ray,
                                              const Candidates& candidates) const {
  const Eigen::Vector3d& o = frame.origin;
  const Eigen::Vector3d& d = ray.direction;
  const Eigen::Vector3d& inv = ray.inverse;
  Hit hit;
  // Ground plane z = 0.
  if (d.z() < -1e-9) {
    hit.t = -o.z() / d.z();
    hit.primitive = -2;
  }
  const int n_boxes = static_cast<int>(world_.boxes.size());
  const int n_spheres = static_cast<int>(world_.spheres.size());
  // The entered face of the nearest box so far (its normal is formed once, at the end).
  int face_axis = 0;
  double face_sign = 0.0;
  double t;
  for (const int* k = candidates.boxes_begin; k != candidates.spheres_begin; ++k) {
    const auto& b = frame.boxes[static_cast<std::size_t>(*k)];
    int axis;
    double sign;
    if (ray_enters_box(b.data(), b.data() + 3, inv, hit.t, &t, &axis, &sign)) {
      hit.t = t;
      hit.primitive = *k;
      face_axis = axis;
      face_sign = sign;
    }
  }
  for (const int* k = candidates.spheres_begin; k != candidates.quads_begin; ++k) {
    const auto& s = frame.spheres[static_cast<std::size_t>(*k - n_boxes)];
    if (!ray_enters_sphere(s.centre_to_origin, s.c, d, hit.t, &t)) continue;
    hit.t = t;
    hit.primitive = *k;
  }
  for (const int* k = candidates.quads_begin; k != candidates.end; ++k) {
    const std::size_t qi = static_cast<std::size_t>(*k - n_boxes - n_spheres);
    const auto& q = world_.quads[qi];
    const Eigen::Matrix3d& R = quad_rotations_[qi];
    const Eigen::Vector3d n = R.col(2);
    const double denom = n.dot(d);
    if (denom >= -1e-12) continue;  // seen from behind or edge-on
    t = frame.quad_distances[qi] / denom;
    if (t <= 1e-6 || t >= hit.t) continue;
    const Eigen::Vector3d local = R.transpose() * (o + t * d - q.T_world_quad.p);
    if (std::abs(local.x()) > q.half_x || std::abs(local.y()) > q.half_y) continue;
    hit.t = t;
    hit.primitive = *k;
    hit.quad_xy = local.head<2>();
    hit.bundle = q.bundle;
  }
  // The winner's normal and material.
  if (hit.primitive < 0) return hit;  // sky or ground (the defaults)
  if (hit.primitive < n_boxes) {
    hit.normal = Eigen::Vector3d::Zero();
    hit.normal[face_axis] = face_sign;
    hit.material = world_.boxes[static_cast<std::size_t>(hit.primitive)].material;
  } else if (hit.primitive < n_boxes + n_spheres) {
    const auto& s = world_.spheres[static_cast<std::size_t>(hit.primitive - n_boxes)];
    hit.normal = (o + hit.t * d - s.centre).normalized();
    hit.material = s.material;
  } else {
    const std::size_t qi = static_cast<std::size_t>(hit.primitive - n_boxes - n_spheres);
    hit.normal = quad_rotations_[qi].col(2);
    hit.material = world_.quads[qi].material;
  }
  return hit;
}

std::optional<double> BridgeRenderer::distance_along(const Eigen::Vector3d& origin,
                                                     const Eigen::Vector3d& direction) const {
  std::vector<int> all(world_.boxes.size() + world_.spheres.size() + world_.quads.size());
  std::iota(all.begin(), all.end(), 0);
  FrameGeometry frame;
  frame.build(world_, quad_rotations_, origin);
  const Hit hit = first_hit(frame, Ray::along(direction.normalized()),
                            Candidates(all, static_cast<int>(world_.boxes.size()),
                                       static_cast<int>(world_.spheres.size())));
  if (hit.primitive == -1 || !(hit.t <= kSkyBeyondM)) return std::nullopt;
  return hit.t;
}

double BridgeRenderer::radiance(const FrameGeometry& frame, const Ray& ray, double footprint_per_m,
                                double t_s, const Candidates& candidates, int* primitive,
                                int* region, LitSurface* surface) const {
  return shade(frame, ray, first_hit(frame, ray, candidates), footprint_per_m, t_s, primitive,
               region, surface);
}

double BridgeRenderer::shade(const FrameGeometry& frame, const Ray& ray, const Hit& hit,
                             double footprint_per_m, double t_s, int* primitive, int* region,
                             LitSurface* surface) const {
  if (surface != nullptr) *surface = LitSurface{};
  const Eigen::Vector3d& o = frame.origin;
  const Eigen::Vector3d& d = ray.direction;
  *primitive = hit.primitive;
  *region = 0;
  const bool sunny = sunny_;
  if (hit.primitive == -1 || hit.t > kSkyBeyondM) {
    *primitive = -1;
    return sky_radiance(sunny);
  }
  const Eigen::Vector3d p = o + hit.t * d;
  // The texture filter's width: the pixel's footprint, stretched at grazing
  // view (up to 50x: far ground at 10 m height; a lower cap left it aliased,
  // flickering from view to view and giving KLT corners that are no points).
  const double footprint = hit.t * footprint_per_m / std::max(0.02, std::abs(hit.normal.dot(d)));
  const unsigned long long seed = world_.config.seed * 7919ull;
  double albedo = 0.5;
  switch (hit.material) {
    case Material::kConcrete: {
      const Eigen::Vector2f q = in_plane(p, hit.normal);
      albedo = 0.58 + 0.16 * fbm(q, 0.35, 3, footprint, seed) +
               0.10 * fbm(q, 6.0, 4, footprint, seed + 11);
      // Formwork lines every 1.2 m in height and 2.4 m along the bridge.
      albedo *= 1.0 - 0.25 * line_pattern(p.z(), 1.2, 0.012, footprint) -
                0.2 * line_pattern(p.x(), 2.4, 0.012, footprint);
      // Cracks: thin ridges of noise.
      if (footprint < 0.02) {
        const double ridge = std::abs(value_noise(Eigen::Vector2f(q * 1.3f), seed + 23));
        albedo *= 1.0 - 0.5 * std::clamp(1.0 - ridge / 0.015, 0.0, 1.0) * (1.0 - footprint / 0.02);
      }
      // Stains: streaks running down vertical faces, blotches under the deck.
      const float stretch = std::abs(hit.normal.z()) > 0.5 ? 0.5f : 2.0f;
      albedo *= 1.0 - 0.15 * std::max(0.0, fbm(Eigen::Vector2f(q.x() * 0.5f, q.y() * stretch), 0.6,
                                               2, footprint, seed + 5));
      break;
    }
    case Material::kGround: {
      const Eigen::Vector2f q = p.head<2>().cast<float>();
      // Patches of grass and gravel, their border blended over the footprint
      // (the patch field's change across it from its gradient).
      const auto patches = [&](const Eigen::Vector2f& at) {
        return fbm(at, kPatchFrequency, 2, footprint, seed + 31);
      };
      const double grass = patches(q);
      const double detail = fbm(q, 4.0, 6, footprint, seed + 37);
      if (settings_.antialias_shading) {
        const float h = static_cast<float>(std::max(footprint, 0.01));
        const double change = std::hypot(patches(q + Eigen::Vector2f(h, 0.0f)) - grass,
                                         patches(q + Eigen::Vector2f(0.0f, h)) - grass) *
                              (footprint / h);
        // Where the footprint approaches the patches' scale (the first
        // octave fades, fbm) their contrast fades with it: a step to the
        // mean at the distance the patches vanish is a line fixed to the
        // pixel grid.
        const double fade = std::clamp((0.5 - kPatchFrequency * footprint) * 4.0, 0.0, 1.0);
        const double w = 0.5 + fade * (ramp(grass, std::max(0.5 * change, 1e-6)) - 0.5);
        albedo = w * (0.30 + 0.18 * detail) + (1.0 - w) * (0.45 + 0.25 * detail);
      } else {
        albedo = 0.5 + grass > 0.5 ? 0.30 + 0.18 * detail : 0.45 + 0.25 * detail;
      }
      break;
    }
    case Material::kWater: {
      const double flow = world_.config.river_flow_mps * t_s;
      const Eigen::Vector3f flowing(static_cast<float>(p.x() + flow),
                                    static_cast<float>(p.y() + (0.12 / 0.35) * flow),
                                    static_cast<float>((0.3 / 0.35) * flow));
      albedo = 0.22 + 0.10 * fbm(flowing, 0.8, 5, footprint, seed + 41);
      break;
    }
    case Material::kFoliage: {
      // Clumps of sunlit leaves and dark gaps between them: high contrast at
      // the leaf scale, so corners lie on the crown rather than only on its
      // silhouette (a sliding occluding contour, not a point). Far away the
      // footprint filters the clumps to their mean grey.
      const double clumps = fbm(Eigen::Vector3f(p.cast<float>()), 3.0, 6, footprint, seed + 43);
      albedo = 0.06 + 0.34 * (0.5 + 0.5 * std::tanh(4.0 * clumps));
      break;
    }
    case Material::kBark:
      albedo = 0.28 + 0.10 * fbm(in_plane(p, hit.normal), 5.0, 4, footprint, seed + 47);
      break;
    case Material::kTag:
      albedo = tag_albedo(hit.bundle, hit.quad_xy.x(), hit.quad_xy.y());
      break;
  }
  albedo = std::clamp(albedo, 0.02, 0.95);
  // Under the deck the sky is hidden: less ambient light.
  const double half_deck = 0.5 * world_.config.deck_width_m + 0.5;
  const double length = world_.config.spans * world_.config.span_m;
  double ambient_scale;
  if (settings_.antialias_shading) {
    // Over a metre at the deck's edges (or the footprint, if wider).
    const double inside = std::min({p.x(), length - p.x(), half_deck - std::abs(p.y()),
                                    world_.config.pier_height_m + 1.0 - p.z()});
    ambient_scale = 1.0 - 0.45 * ramp(inside, std::max(0.5, 0.5 * footprint));
  } else {
    const bool under_deck = p.x() > 0.0 && p.x() < length && std::abs(p.y()) < half_deck &&
                            p.z() < world_.config.pier_height_m + 1.0;
    ambient_scale = under_deck ? 0.55 : 1.0;
  }
  double irradiance;
  if (sunny) {
    const double cosine = hit.normal.dot(settings_.sun_direction);
    const bool lit = cosine > 0.0 && !in_shadow(p + 1e-4 * hit.normal);
    if (lit && settings_.antialias_shading) *region |= kRegionLit;
    const double ambient = 0.28 * ambient_scale * (0.7 + 0.3 * hit.normal.z());
    if (surface != nullptr && cosine > 0.0) {
      *surface = {p, hit.normal, albedo * ambient, albedo * (ambient + 1.15 * cosine)};
    }
    irradiance = ambient + (lit ? 1.15 * cosine : 0.0);
  } else {
    irradiance = ambient_scale * (0.62 + 0.2 * hit.normal.z());
  }
  const double surface_radiance = albedo * irradiance;
  if (!settings_.antialias_shading) return surface_radiance;
  // Haze: the far field fades into the sky over the last 40 % of the range
  // instead of ending at kSkyBeyondM in a step that pixel-centre samples
  // draw as a staircase fixed to the pixel grid (corners that do not turn
  // with the camera; experiments/stereo_truth).
  const double haze = std::clamp((hit.t - 0.6 * kSkyBeyondM) / (0.4 * kSkyBeyondM), 0.0, 1.0);
  const double h = haze * haze * (3.0 - 2.0 * haze), sky = sky_radiance(sunny);
  if (surface != nullptr && surface->lit > 0.0) {  // a shadow border's two sides, hazed alike
    surface->unlit = (1.0 - h) * surface->unlit + h * sky;
    surface->lit = (1.0 - h) * surface->lit + h * sky;
  }
  return (1.0 - h) * surface_radiance + h * sky;
}

// One function (tile culling, pass 1, pass 2) whose lambdas keep the loops'
// state in registers: docs/decisions/renderer_in_one_unit.md.
cv::Mat BridgeRenderer::render_radiance(const CameraModel& camera, const Pose& T_world_cam,
                                        double t_s) const {
  const int W = camera.width(), H = camera.height();
  const std::shared_ptr<const RayTable> rays = ray_table(camera);
  const std::vector<Eigen::Vector2d>& table = rays->normalized;
  const int TW = W + 2;
  const auto normalized_at = [&](double u, double v) -> Eigen::Vector2d {
    const double fu = std::clamp(u, -1.0, W - 1e-9), fv = std::clamp(v, -1.0, H - 1e-9);
    const int iu = static_cast<int>(std::floor(fu)), iv = static_cast<int>(std::floor(fv));
    const double a = fu - iu, b = fv - iv;
    const auto at = [&](int du, int dv) -> Eigen::Vector2d {
      return table[static_cast<std::size_t>((iv + 1 + dv) * TW + (iu + 1 + du))];
    };
    return ((1 - a) * (1 - b)) * at(0, 0) + (a * (1 - b)) * at(1, 0) + ((1 - a) * b) * at(0, 1) +
           (a * b) * at(1, 1);
  };
  const Eigen::Matrix3d R = T_world_cam.q.toRotationMatrix();
  const Eigen::Vector3d origin = T_world_cam.p;
  const auto world_ray = [&](double u, double v) -> Eigen::Vector3d {
    const Eigen::Vector2d n = normalized_at(u, v);
    return (R * Eigen::Vector3d(n.x(), n.y(), 1.0)).normalized();
  };
  const auto pixel_ray = [&](int u, int v) -> Eigen::Vector3d {  // at a pixel centre
    const Eigen::Vector2d& n = table[static_cast<std::size_t>((v + 1) * TW + (u + 1))];
    return (R * Eigen::Vector3d(n.x(), n.y(), 1.0)).normalized();
  };
  // Ray footprint per metre of distance: one pixel's angle.
  const double footprint_per_m = camera.from_pixel({1, 0}).x() - camera.from_pixel({0, 0}).x();

  // Tile culling: each primitive goes to the tiles its projected bounds cover.
  const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;
  // Scratch buffers reused across frames (fresh megabyte buffers per frame
  // cost page faults): leased from a pool, one per concurrent render.
  std::unique_ptr<Scratch> lease;
  {
    const std::lock_guard<std::mutex> lock(scratch_mutex_);
    if (!scratch_pool_.empty()) {
      lease = std::move(scratch_pool_.back());
      scratch_pool_.pop_back();
    }
  }
  if (!lease) lease = std::make_unique<Scratch>();
  Scratch& scratch = *lease;
  std::vector<std::vector<int>>& tiles = scratch.tiles;
  tiles.resize(static_cast<std::size_t>(tiles_x * tiles_y));
  for (auto& tile : tiles) tile.clear();
  const Pose T_cam_world = T_world_cam.inverse();
  // The part of a box in front of the near plane z_cam = kNear is the convex
  // hull of its corners in front and of its edges' crossings of the plane;
  // their projections bound it on screen.
  constexpr double kNear = 0.05;
  const auto assign = [&](int index, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    Eigen::Vector3d corners[8];
    for (int c = 0; c < 8; ++c) {
      corners[c] = T_cam_world * Eigen::Vector3d(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(),
                                                 c & 4 ? hi.z() : lo.z());
    }
    double u0 = kInfinity, v0 = kInfinity, u1 = -kInfinity, v1 = -kInfinity;
    int in_front = 0;
    const auto include = [&](const Eigen::Vector3d& p) {
      // Corners through the distortion model; near-plane crossings (far off
      // the image, where distortion polynomials are meaningless) as pinhole.
      const Eigen::Vector2d n = p.head<2>() / p.z();
      const Eigen::Vector2d px =
          n.squaredNorm() < 4.0 ? camera.to_pixel(camera.distort(n)) : camera.to_pixel(n);
      u0 = std::min(u0, px.x());
      v0 = std::min(v0, px.y());
      u1 = std::max(u1, px.x());
      v1 = std::max(v1, px.y());
    };
    for (const auto& p : corners) {
      if (p.z() >= kNear) {
        include(p);
        ++in_front;
      }
    }
    if (in_front == 0) return;  // entirely behind the camera
    if (in_front < 8) {
      for (int a = 0; a < 8; ++a) {
        for (int bit = 1; bit < 8; bit <<= 1) {
          const int b = a | bit;
          if (b == a) continue;
          const Eigen::Vector3d &p = corners[a], &q = corners[b];
          if ((p.z() < kNear) == (q.z() < kNear)) continue;
          include(p + (kNear - p.z()) / (q.z() - p.z()) * (q - p));
        }
      }
    }
    const double margin = 8.0;
    if (u1 < -margin || v1 < -margin || u0 > W + margin || v0 > H + margin) return;
    const int tx0 =
        std::max(0, static_cast<int>(std::floor((std::max(u0, -1e6) - margin) / kTile)));
    const int ty0 =
        std::max(0, static_cast<int>(std::floor((std::max(v0, -1e6) - margin) / kTile)));
    const int tx1 =
        std::min(tiles_x - 1, static_cast<int>(std::floor((std::min(u1, 1e6) + margin) / kTile)));
    const int ty1 =
        std::min(tiles_y - 1, static_cast<int>(std::floor((std::min(v1, 1e6) + margin) / kTile)));
    for (int ty = ty0; ty <= ty1; ++ty) {
      for (int tx = tx0; tx <= tx1; ++tx)
        tiles[static_cast<std::size_t>(ty * tiles_x + tx)].push_back(index);
    }
  };
  int index = 0;
  for (const auto& b : world_.boxes) assign(index++, b.min, b.max);
  for (const auto& s : world_.spheres) {
    assign(index++, s.centre - Eigen::Vector3d::Constant(s.radius),
           s.centre + Eigen::Vector3d::Constant(s.radius));
  }
  for (const auto& q : world_.quads) {
    const Eigen::Matrix3d Rq = q.T_world_quad.q.toRotationMatrix();
    const Eigen::Vector3d extent =
        (Rq.col(0) * q.half_x).cwiseAbs() + (Rq.col(1) * q.half_y).cwiseAbs();
    assign(index++, q.T_world_quad.p - extent, q.T_world_quad.p + extent);
  }
  FrameGeometry& frame = scratch.frame;
  frame.build(world_, quad_rotations_, origin);
  std::vector<Candidates>& tile_candidates = scratch.tile_candidates;
  tile_candidates.clear();
  for (const auto& tile : tiles) {
    tile_candidates.emplace_back(tile, static_cast<int>(world_.boxes.size()),
                                 static_cast<int>(world_.spheres.size()));
  }

  // Glare (sunny, the sun not hidden by the deck from the camera): light
  // scattered in the lens, a halo around the sun's direction and a veil that
  // lowers contrast on the side of the image facing the sun.
  const bool glare = sunny_ && settings_.glare > 0.0 && !in_shadow(origin);
  // Pass 1: one sample per pixel centre; remember what it hit (and, for the
  // glare, the angle of its ray to the sun).
  std::vector<double>& sun_cosine = scratch.sun_cosine;
  if (glare) sun_cosine.resize(static_cast<std::size_t>(W * H));
  std::vector<float>& value = scratch.value;
  std::vector<int>& hit_id = scratch.hit_id;
  std::vector<unsigned char>& region = scratch.region;
  value.resize(static_cast<std::size_t>(W * H));
  hit_id.resize(static_cast<std::size_t>(W * H));
  region.resize(static_cast<std::size_t>(W * H));
  // A row of rays formed together: a tile's row, or a row of subsamples.
  std::array<Ray, std::max(kTile, kMaxTagSamples)> row_rays;
  std::array<Hit, kTile> row_hits;  // what a tile row's rays hit, found before any is shaded
  for (int ty = 0; ty < tiles_y; ++ty) {
    for (int tx = 0; tx < tiles_x; ++tx) {
      const Candidates& candidates = tile_candidates[static_cast<std::size_t>(ty * tiles_x + tx)];
      const int u0 = tx * kTile, u1 = std::min(W, (tx + 1) * kTile);
      for (int v = ty * kTile; v < std::min(H, (ty + 1) * kTile); ++v) {
        // The row's rays first, in a loop of their own: their square roots
        // and divisions overlap instead of heading each pixel's chain.
        for (int u = u0; u < u1; ++u)
          row_rays[static_cast<std::size_t>(u - u0)].direction = pixel_ray(u, v);
        for (int u = u0; u < u1; ++u) row_rays[static_cast<std::size_t>(u - u0)].invert();
        for (int u = u0; u < u1; ++u) {
          const std::size_t k = static_cast<std::size_t>(u - u0);
          row_hits[k] = first_hit(frame, row_rays[k], candidates);
        }
        for (int u = u0; u < u1; ++u) {
          int id = -1, shading = 0;
          const std::size_t k = static_cast<std::size_t>(u - u0);
          const Ray& ray = row_rays[k];
          const std::size_t i = static_cast<std::size_t>(v * W + u);
          value[i] = static_cast<float>(
              shade(frame, ray, row_hits[k], footprint_per_m, t_s, &id, &shading));
          hit_id[i] = id;
          region[i] = static_cast<unsigned char>(shading);
          if (glare) sun_cosine[i] = std::max(0.0, ray.direction.dot(settings_.sun_direction));
        }
      }
    }
  }
  // Pass 2, row by row: supersample pixels on an edge between primitives and
  // on tags, add the glare, write the image.
  const int n_quads_start = static_cast<int>(world_.boxes.size() + world_.spheres.size());
  const int n = settings_.edge_samples;
  const auto is_tag = [&](int hit) {
    return hit >= n_quads_start &&
           world_.quads[static_cast<std::size_t>(hit - n_quads_start)].material == Material::kTag;
  };
  // Whether a pixel is on an edge: kPrimitiveEdge where a 4-neighbour's
  // centre saw another primitive (or the pixel is on a quad), kRegionEdge
  // where only the lit region changes, else 0.
  constexpr int kPrimitiveEdge = 1, kRegionEdge = 2;
  // A row's edge kinds at once. Beyond the image border a pixel is compared
  // with itself (no edge), so the loop has no branches.
  std::vector<unsigned char>& edges = scratch.edges;
  edges.resize(static_cast<std::size_t>(W));
  const auto find_edges = [&](int v) {
    const std::size_t row = static_cast<std::size_t>(v * W);
    const std::size_t up = v > 0 ? row - static_cast<std::size_t>(W) : row;
    const std::size_t down = v + 1 < H ? row + static_cast<std::size_t>(W) : row;
    const int* ids = hit_id.data();
    const unsigned char* regions = region.data();
    for (int u = 0; u < W; ++u) {
      const std::size_t k = row + static_cast<std::size_t>(u);
      const std::size_t left = u > 0 ? k - 1 : k, right = u + 1 < W ? k + 1 : k;
      const std::size_t above = up + static_cast<std::size_t>(u),
                        below = down + static_cast<std::size_t>(u);
      const int id = ids[k];
      const bool primitive_edge = (id >= n_quads_start) | (ids[left] != id) | (ids[right] != id) |
                                  (ids[above] != id) | (ids[below] != id);
      const unsigned char r = regions[k];
      const bool region_edge = (regions[left] != r) | (regions[right] != r) |
                               (regions[above] != r) | (regions[below] != r);
      edges[static_cast<std::size_t>(u)] = static_cast<unsigned char>(
          primitive_edge ? kPrimitiveEdge : (region_edge ? kRegionEdge : 0));
    }
  };
  // An edge pixel's radiance: the mean of its supersamples.
  const auto supersampled_value = [&](int u, int v, bool primitive_edge) -> float {
    const int id = hit_id[static_cast<std::size_t>(v * W + u)];
    const int shading = region[static_cast<std::size_t>(v * W + u)];
    const Candidates& candidates =
        tile_candidates[static_cast<std::size_t>((v / kTile) * tiles_x + u / kTile)];
    if (!primitive_edge) {
      // A shadow border across one surface: the fraction of the pixel's
      // footprint in sunlight, from shadow tests where the n x n subpixel
      // rays meet the surface's tangent plane (texture is band-limited
      // already; only the sunlight steps).
      int unused = 0, unused_region = 0;
      LitSurface surface;
      radiance(frame, Ray::along(pixel_ray(u, v)), footprint_per_m, t_s, candidates, &unused,
               &unused_region, &surface);
      if (surface.lit > surface.unlit) {
        int lit = 0;
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < n; ++i) {
            const Eigen::Vector3d ray = world_ray(u - 0.5 + (i + 0.5) / n, v - 0.5 + (j + 0.5) / n);
            const double along = surface.normal.dot(ray);
            if (!(along < -1e-9)) continue;
            const double t = surface.normal.dot(surface.point - origin) / along;
            lit += !in_shadow(origin + t * ray + 1e-4 * surface.normal);
          }
        }
        return static_cast<float>(surface.unlit +
                                  (surface.lit - surface.unlit) * lit / static_cast<double>(n * n));
      }
    }
    // Samples are band-limited at the pixel's footprint, like pass 1: the
    // supersampling resolves geometric edges and tag cells, not texture.
    // Row j of a grid x grid pattern of subsample rays, formed together (as in pass 1).
    const auto subsample_rays = [&](int j, int grid) {
      const double sv = v - 0.5 + (j + 0.5) / grid;
      for (int i = 0; i < grid; ++i) {
        row_rays[static_cast<std::size_t>(i)].direction = world_ray(u - 0.5 + (i + 0.5) / grid, sv);
      }
      for (int i = 0; i < grid; ++i) row_rays[static_cast<std::size_t>(i)].invert();
    };
    const auto sample = [&](int i, int* hit, int* hit_region) {
      return radiance(frame, row_rays[static_cast<std::size_t>(i)], footprint_per_m, t_s,
                      candidates, hit, hit_region);
    };
    // A 2x2 look first: if the edge does not cross this pixel (all four hit
    // the centre's primitive in its region, not a tag), their mean is the pixel.
    double sum = 0.0;
    bool uniform = id < n_quads_start, on_tag = is_tag(id);
    for (int j = 0; j < 2; ++j) {
      subsample_rays(j, 2);
      for (int i = 0; i < 2; ++i) {
        int hit = -1, hit_region = 0;
        sum += sample(i, &hit, &hit_region);
        uniform = uniform && hit == id && hit_region == shading;
        on_tag = on_tag || is_tag(hit);
      }
    }
    if (uniform) return static_cast<float>(sum / 4.0);
    // Tag pixels get the finer grid: a grid of k point samples puts an edge
    // to within 1/(2k) of a pixel, and the tags' pose is read from their edges.
    const int grid = on_tag ? std::max(n, settings_.tag_samples) : n;
    sum = 0.0;
    int unused = 0, unused_region = 0;
    for (int j = 0; j < grid; ++j) {
      subsample_rays(j, grid);
      for (int i = 0; i < grid; ++i) sum += sample(i, &unused, &unused_region);
    }
    return static_cast<float>(sum / (grid * grid));
  };
  cv::Mat radiance_image(H, W, CV_32FC1);
  for (int v = 0; v < H; ++v) {
    auto* row = radiance_image.ptr<float>(v);
    find_edges(v);
    for (int u = 0; u < W; ++u) {
      // The centre sample, or on an edge the mean of the supersamples.
      const int edge = n == 1 ? 0 : edges[static_cast<std::size_t>(u)];
      double radiance_here = edge == 0 ? value[static_cast<std::size_t>(v * W + u)]
                                       : supersampled_value(u, v, edge == kPrimitiveEdge);
      if (glare) {
        const double c = sun_cosine[static_cast<std::size_t>(v * W + u)];
        const double c2 = c * c, c4 = c2 * c2;
        // The halo beyond 28 degrees from the sun (under exp(-60)) is below
        // half an ulp of the sum it joins: skipped, the same pixels (the
        // benchmark's checksum).
        const double halo = c > 0.88 ? 0.6 * std::exp((c - 1.0) / 0.002) : 0.0;
        radiance_here += settings_.glare * (halo + 0.12 * c4 * c4);
      }
      row[u] = static_cast<float>(radiance_here);
    }
  }
  const std::lock_guard<std::mutex> lock(scratch_mutex_);
  scratch_pool_.push_back(std::move(lease));
  return radiance_image;
}

cv::Mat BridgeRenderer::expose(const cv::Mat& radiance, unsigned long long noise_seed) const {
  // Sensor: exposure to digital numbers, shot noise (Poisson in electrons,
  // Gaussian approximation) plus read noise (one Gaussian of the summed
  // variance), 8-bit quantisation.
  const int W = radiance.cols, H = radiance.rows;
  cv::Mat image(H, W, CV_8UC1);
  const std::vector<float>& gaussian = gaussian_table();
  const unsigned long long frame_key = splitmix64(noise_seed);
  const double read_variance = settings_.read_noise_dn * settings_.read_noise_dn;
  for (int v = 0; v < H; ++v) {
    auto* row = image.ptr<unsigned char>(v);
    const auto* in = radiance.ptr<float>(v);
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v * W + u);
      double dn = 255.0 * settings_.exposure * in[u];
      if (settings_.noise) {
        const double variance = std::max(0.0, dn) * settings_.gain_dn_per_electron + read_variance;
        dn += std::sqrt(variance) * gaussian[splitmix64(frame_key ^ i) >> 48];
      }
      row[u] = static_cast<unsigned char>(std::clamp(static_cast<int>(dn + 0.5), 0, 255));
    }
  }
  return image;
}

cv::Mat BridgeRenderer::render(const CameraModel& camera, const Pose& T_world_cam, double t_s,
                               unsigned long long noise_seed) const {
  return expose(render_radiance(camera, T_world_cam, t_s), noise_seed);
}

}  // namespace fmc
