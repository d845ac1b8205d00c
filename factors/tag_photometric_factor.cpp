#include "factors/tag_photometric_factor.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "core/error.hpp"

namespace fmc {

namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// What every pixel of one tag in one camera shares at a body pose: the
// camera centre (offset a_world from the body origin) in the tag frame, the
// rotation taking a camera ray to the tag frame, and the quaternion's
// tangent map.
struct TagView {
  Eigen::Matrix3d R_tag_world, R_world_cam, R_tag_cam;
  Eigen::Vector3d a_world, o_tag;
  Eigen::Matrix<double, 3, 4> two_Q_transposed;
};

TagView tag_view(const double* pose, const Pose& T_tag_world, const Pose& T_body_cam) {
  const Eigen::Map<const Eigen::Vector3d> p_world_body(pose);
  const Eigen::Quaterniond q_world_body(Eigen::Map<const Eigen::Vector4d>(pose + 3));
  TagView v;
  const Eigen::Matrix3d R_world_body = q_world_body.toRotationMatrix();
  v.R_tag_world = T_tag_world.q.toRotationMatrix();
  v.R_world_cam = R_world_body * T_body_cam.q.toRotationMatrix();
  v.R_tag_cam = v.R_tag_world * v.R_world_cam;
  v.a_world = R_world_body * T_body_cam.p;
  v.o_tag = v.R_tag_world * (p_world_body + v.a_world) + T_tag_world.p;
  // Ceres' quaternion tangent delta rotates by exp(delta) q with angle 2|delta|
  // (theta = 2 delta); its PlusJacobian Q (4 x 3, orthonormal columns) gives the
  // ambient row as (2 dr/dtheta) Q^T, since Q^T Q = I.
  const Eigen::Vector3d q_vec = q_world_body.vec();
  Eigen::Matrix<double, 4, 3> Q;
  Q.topRows<3>() = q_world_body.w() * Eigen::Matrix3d::Identity() - skew(q_vec);
  Q.row(3) = -q_vec.transpose();
  v.two_Q_transposed = 2.0 * Q.transpose();
  return v;
}

// One pixel's residual (I - (a + b W)) / sigma and, when asked, its rows
// d/dpose (7, ambient) and d/dresponse (2); false when the ray misses the tag
// plane.
bool pixel_residual(const TagView& v, const TagPixelSample& sample, const TagPattern& pattern,
                    double tag_size_m, const double* response, double sigma_dn, double* residual,
                    double* d_pose, double* d_response) {
  const Eigen::Vector3d d = v.R_tag_cam * sample.ray_cam;
  const Eigen::Vector3d& o = v.o_tag;
  if (!(d.z() * o.z() < 0.0)) return false;
  const double s = -o.z() / d.z();
  const Eigen::Vector3d X = o + s * d;
  if (!X.allFinite()) return false;
  Eigen::Vector2d gradient;
  const double w = pattern.box_filtered(X.x(), X.y(), sample.half_footprint_x_m,
                                        sample.half_footprint_y_m, tag_size_m, &gradient);
  *residual = (sample.intensity_dn - response[0] - response[1] * w) / sigma_dn;
  if (d_response != nullptr) {
    d_response[0] = -1.0 / sigma_dn;
    d_response[1] = -w / sigma_dn;
  }
  if (d_pose != nullptr) {
    // The hit point moves with the ray's origin and direction, projected
    // along the ray onto the plane: dX = P (do + s dd), P = I - d e_z^T / d_z.
    // do = R_tw (dp + dtheta x a_w), dd = R_tw (dtheta x d_w), so
    //   dX/dp = P R_tw,  dX/dtheta = -P R_tw [a_w + s d_w]x  (theta: world, left).
    const Eigen::RowVector3d dr_dX =
        (-response[1] / sigma_dn) * Eigen::RowVector3d(gradient.x(), gradient.y(), 0.0);
    Eigen::RowVector3d dr_dX_P = dr_dX;
    dr_dX_P.z() -= dr_dX.dot(d) / d.z();
    const Eigen::RowVector3d dr_dp = dr_dX_P * v.R_tag_world;
    const Eigen::Vector3d d_world = v.R_world_cam * sample.ray_cam;
    const Eigen::RowVector3d dr_dtheta = -dr_dp * skew(v.a_world + s * d_world);
    Eigen::Map<Eigen::Matrix<double, 1, 7>> J(d_pose);
    J.head<3>() = dr_dp;
    J.tail<4>() = dr_dtheta * v.two_Q_transposed;
  }
  return true;
}

}  // namespace

TagPhotometricCost::TagPhotometricCost(const TagPixelSample& sample,
                                       std::shared_ptr<const TagPattern> pattern, double tag_size_m,
                                       const Pose& T_world_tag, const Pose& T_cam_body,
                                       double sigma_dn)
    : sample_(sample),
      pattern_(std::move(pattern)),
      tag_size_m_(tag_size_m),
      T_tag_world_(T_world_tag.inverse()),
      T_body_cam_(T_cam_body.inverse()),
      sigma_dn_(sigma_dn) {}

bool TagPhotometricCost::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  const TagView view = tag_view(parameters[0], T_tag_world_, T_body_cam_);
  return pixel_residual(view, sample_, *pattern_, tag_size_m_, parameters[1], sigma_dn_, residuals,
                        jacobians != nullptr ? jacobians[0] : nullptr,
                        jacobians != nullptr ? jacobians[1] : nullptr);
}

TagPhotometricPatchCost::TagPhotometricPatchCost(std::vector<TagPixelSample> samples,
                                                 std::shared_ptr<const TagPattern> pattern,
                                                 double tag_size_m, const Pose& T_world_tag,
                                                 const Pose& T_cam_body, double sigma_dn,
                                                 double huber_threshold)
    : samples_(std::move(samples)),
      pattern_(std::move(pattern)),
      tag_size_m_(tag_size_m),
      T_tag_world_(T_world_tag.inverse()),
      T_body_cam_(T_cam_body.inverse()),
      sigma_dn_(sigma_dn),
      huber_threshold_(huber_threshold) {
  set_num_residuals(static_cast<int>(samples_.size()));
  mutable_parameter_block_sizes()->assign({7, 2});
}

bool TagPhotometricPatchCost::Evaluate(double const* const* parameters, double* residuals,
                                       double** jacobians) const {
  const TagView view = tag_view(parameters[0], T_tag_world_, T_body_cam_);
  const double k = huber_threshold_;
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    double* d_pose =
        jacobians != nullptr && jacobians[0] != nullptr ? jacobians[0] + 7 * i : nullptr;
    double* d_response =
        jacobians != nullptr && jacobians[1] != nullptr ? jacobians[1] + 2 * i : nullptr;
    double r = 0.0;
    if (!pixel_residual(view, samples_[i], *pattern_, tag_size_m_, parameters[1], sigma_dn_, &r,
                        d_pose, d_response))
      return false;
    // Huber, rho(s) = s below k^2 and 2 k sqrt(s) - k^2 above: beyond k the
    // residual is sign(r) sqrt(2 k |r| - k^2), of slope k / |that|.
    if (k > 0.0 && std::abs(r) > k) {
      const double robust = std::sqrt(2.0 * k * std::abs(r) - k * k);
      const double slope = k / robust;
      r = std::copysign(robust, r);
      if (d_pose != nullptr)
        for (int j = 0; j < 7; ++j) d_pose[j] *= slope;
      if (d_response != nullptr)
        for (int j = 0; j < 2; ++j) d_response[j] *= slope;
    }
    residuals[i] = r;
  }
  return true;
}

namespace {

void append_raw(const Pose& pose, std::vector<double>* out) {
  out->insert(out->end(), pose.p.data(), pose.p.data() + 3);
  out->insert(out->end(), pose.q.coeffs().data(), pose.q.coeffs().data() + 4);
}

Pose raw_pose(const double* v) {
  Pose pose;
  pose.p = Eigen::Map<const Eigen::Vector3d>(v);
  pose.q.coeffs() = Eigen::Map<const Eigen::Vector4d>(v + 3);
  return pose;
}

constexpr std::size_t kPixelValues = 6;
constexpr std::size_t kFixedValues = 1 + 1 + 7 + 7 + 2;  // cells, size, two poses, sigma, huber

}  // namespace

std::vector<double> TagPhotometricPatchMeasurement::encode() const {
  std::vector<double> out;
  out.reserve(kFixedValues + pattern.white.size() + kPixelValues * samples.size());
  out.push_back(pattern.cells);
  for (const std::uint8_t w : pattern.white) out.push_back(w);
  out.push_back(tag_size_m);
  append_raw(T_world_tag, &out);
  append_raw(T_cam_body, &out);
  out.push_back(sigma_dn);
  out.push_back(huber_threshold);
  for (const TagPixelSample& p : samples) {
    out.push_back(p.intensity_dn);
    out.insert(out.end(), p.ray_cam.data(), p.ray_cam.data() + 3);
    out.push_back(p.half_footprint_x_m);
    out.push_back(p.half_footprint_y_m);
  }
  return out;
}

TagPhotometricPatchMeasurement TagPhotometricPatchMeasurement::decode(
    const std::vector<double>& values) {
  const auto fail = [](const std::string& what) {
    throw Error("tag_photometric_patch measurement: " + what);
  };
  if (values.empty()) fail("empty");
  const double cells = values[0];
  if (!(cells >= 3.0 && cells <= 64.0) || cells != std::floor(cells))
    fail("pattern of " + std::to_string(cells) + " cells (3 to 64)");
  const auto n = static_cast<std::size_t>(cells);
  const std::size_t fixed = kFixedValues + n * n;
  if (values.size() < fixed || (values.size() - fixed) % kPixelValues != 0)
    fail(std::to_string(values.size()) + " values do not make a " + std::to_string(n) + "x" +
         std::to_string(n) + " pattern and whole pixels");
  TagPhotometricPatchMeasurement m;
  m.pattern.cells = static_cast<int>(n);
  std::size_t at = 1;
  for (std::size_t i = 0; i < n * n; ++i) {
    const double w = values[at++];
    if (w != 0.0 && w != 1.0) fail("pattern cells must be 0 (black) or 1 (white)");
    m.pattern.white.push_back(static_cast<std::uint8_t>(w));
  }
  m.tag_size_m = values[at++];
  m.T_world_tag = raw_pose(&values[at]);
  at += 7;
  m.T_cam_body = raw_pose(&values[at]);
  at += 7;
  m.sigma_dn = values[at++];
  m.huber_threshold = values[at++];
  if (!(m.tag_size_m > 0.0)) fail("tag size must be positive");
  if (!(m.sigma_dn > 0.0)) fail("sigma_dn must be positive");
  while (at < values.size()) {
    TagPixelSample p;
    p.intensity_dn = values[at];
    p.ray_cam = Eigen::Vector3d(values[at + 1], values[at + 2], values[at + 3]);
    p.half_footprint_x_m = values[at + 4];
    p.half_footprint_y_m = values[at + 5];
    m.samples.push_back(p);
    at += kPixelValues;
  }
  if (m.samples.empty()) fail("no pixels");
  return m;
}

std::unique_ptr<ceres::CostFunction> TagPhotometricPatchFactor::create_cost(
    const FactorRecord& record) const {
  validate_record(*this, record);
  TagPhotometricPatchMeasurement m = TagPhotometricPatchMeasurement::decode(record.measurement);
  const double s = std::sqrt(record.weight) * record.sqrt_information[0];
  if (!(s > 0.0))
    throw Error("tag_photometric_patch: sqrt-information and weight must be positive");
  // s = 1 (the refiner's records) keeps sigma_dn as it is, bit for bit.
  const double sigma_dn = s == 1.0 ? m.sigma_dn : m.sigma_dn / s;
  return std::make_unique<TagPhotometricPatchCost>(
      std::move(m.samples), std::make_shared<const TagPattern>(std::move(m.pattern)), m.tag_size_m,
      m.T_world_tag, m.T_cam_body, sigma_dn, m.huber_threshold);
}

}  // namespace fmc
