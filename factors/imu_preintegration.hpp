// IMU preintegration between keyframes (paper Sec. 3.2, Eq. 6-8 and 15), on
// the manifold with midpoint integration, in three parts:
//   ImuNoiseParameters  the Kalibr densities and random walks, gravity;
//   ImuPreintegrator    accumulates Delta p, Delta v, Delta q from raw
//                       samples at the linearisation biases, propagates the
//                       15x15 covariance and the bias Jacobians (first-order
//                       bias correction), and repropagates from its stored
//                       samples when the bias estimate moves far;
//   imu_preintegration  the factor: the 15-dimensional residual of Eq. 15
//                       between (pose_i, speed_bias_i) and (pose_j,
//                       speed_bias_j), whitened by the propagated covariance.
// Error-state order (residual and covariance): [delta p, delta theta,
// delta v, delta b_a, delta b_g]. The speed-bias block is [v (world), b_a, b_g].
// The world frame is z up with gravity (0, 0, -g); the accelerometer reads
// the specific force R^T (a + g e_z).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "core/calibration.hpp"
#include "core/imu_sample.hpp"
#include "factors/factor_type.hpp"

namespace fmc {

using Matrix15d = Eigen::Matrix<double, 15, 15>;

struct ImuNoiseParameters {
  double accel_noise_density = 0.0;  // m/s^2/sqrt(Hz)
  double gyro_noise_density = 0.0;   // rad/s/sqrt(Hz)
  double accel_random_walk = 0.0;    // m/s^3/sqrt(Hz)
  double gyro_random_walk = 0.0;     // rad/s^2/sqrt(Hz)
  double gravity = 9.81;             // m/s^2
};
ImuNoiseParameters imu_noise_from_kalibr(const ImuCalibration& calibration, double gravity = 9.81);

class ImuPreintegrator {
 public:
  ImuPreintegrator(const ImuNoiseParameters& noise, const Eigen::Vector3d& accel_bias,
                   const Eigen::Vector3d& gyro_bias);

  // Adds the next sample; the first one only sets the start. Samples must be
  // strictly increasing in time and finite.
  void add(const ImuSample& sample);
  // Integrates again from the stored samples at new linearisation biases.
  void repropagate(const Eigen::Vector3d& accel_bias, const Eigen::Vector3d& gyro_bias);
  // A gap in the IMU stream from `from` to `to`: steps inside it are
  // integrated with `gap_noise` (the motion nothing measured: densities of
  // the drone's unknown acceleration and rate, far above the sensor's), so the
  // preintegration bridges the gap with an honest covariance. Register a gap
  // before adding the samples inside or at its end.
  void add_gap(TimeNs from, TimeNs to, const ImuNoiseParameters& gap_noise);

  double dt() const { return dt_; }
  TimeNs start() const { return samples_.empty() ? 0 : samples_.front().t; }
  TimeNs end() const { return samples_.empty() ? 0 : samples_.back().t; }
  const Eigen::Vector3d& delta_p() const { return delta_p_; }
  const Eigen::Quaterniond& delta_q() const { return delta_q_; }
  const Eigen::Vector3d& delta_v() const { return delta_v_; }
  const Eigen::Vector3d& accel_bias() const { return accel_bias_; }
  const Eigen::Vector3d& gyro_bias() const { return gyro_bias_; }
  // d(error state at j) / d(error state at i, biases): holds the bias Jacobians.
  const Matrix15d& jacobian() const { return jacobian_; }
  const Matrix15d& covariance() const { return covariance_; }
  const ImuNoiseParameters& noise() const { return noise_; }
  std::size_t size() const { return samples_.size(); }

 private:
  void reset();
  void integrate(const ImuSample& from, const ImuSample& to);
  void integrate_step(const ImuSample& from, const ImuSample& to, const ImuNoiseParameters& noise);

  struct Gap {
    TimeNs from, to;
    ImuNoiseParameters noise;
  };
  ImuNoiseParameters noise_;
  std::vector<Gap> gaps_;
  Eigen::Vector3d accel_bias_, gyro_bias_;
  std::vector<ImuSample> samples_;
  double dt_ = 0.0;
  Eigen::Vector3d delta_p_, delta_v_;
  Eigen::Quaterniond delta_q_;
  Matrix15d jacobian_, covariance_;
};

// What an imu_preintegration record measures: the preintegrated motion, its
// first-order bias Jacobians at the linearisation biases, and gravity.
// Encoded (63 values): dt; delta p (3); delta q (x,y,z,w); delta v (3); dp/dba,
// dp/dbg, dq/dbg, dv/dba, dv/dbg (row-major 3x3 each); b_a, b_g; gravity.
struct ImuPreintegrationMeasurement {
  static constexpr int kSize = 63;
  double dt = 0.0;
  Eigen::Vector3d delta_p = Eigen::Vector3d::Zero(), delta_v = Eigen::Vector3d::Zero();
  Eigen::Quaterniond delta_q = Eigen::Quaterniond::Identity();
  Eigen::Matrix3d dp_dba = Eigen::Matrix3d::Zero(), dp_dbg = Eigen::Matrix3d::Zero(),
                  dq_dbg = Eigen::Matrix3d::Zero(), dv_dba = Eigen::Matrix3d::Zero(),
                  dv_dbg = Eigen::Matrix3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero(), gyro_bias = Eigen::Vector3d::Zero();
  double gravity = 0.0;

  static ImuPreintegrationMeasurement of(const ImuPreintegrator& preintegration);
  std::vector<double> encode() const;
  // From kSize values (FactorType::create_cost checks the size first).
  static ImuPreintegrationMeasurement decode(const std::vector<double>& values);
};

// S with S^T S = covariance^-1 (row-major, for FactorRecord::sqrt_information).
std::vector<double> imu_preintegration_sqrt_information(const ImuPreintegrator& preintegration);

struct ImuPreintegrationResidual {
  ImuPreintegrationResidual(const ImuPreintegrationMeasurement& measurement,
                            const Matrix15d& whitening);

  template <typename T>
  bool operator()(const T* const pose_i, const T* const speed_bias_i, const T* const pose_j,
                  const T* const speed_bias_j, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Vec3> p_i(pose_i), p_j(pose_j);
    const Eigen::Map<const Eigen::Quaternion<T>> q_i(pose_i + 3), q_j(pose_j + 3);
    const Eigen::Map<const Vec3> v_i(speed_bias_i), ba_i(speed_bias_i + 3), bg_i(speed_bias_i + 6);
    const Eigen::Map<const Vec3> v_j(speed_bias_j), ba_j(speed_bias_j + 3), bg_j(speed_bias_j + 6);
    // First-order bias correction of the preintegrated values.
    const Vec3 dba = ba_i - accel_bias_.cast<T>(), dbg = bg_i - gyro_bias_.cast<T>();
    // (Double matrices times Jet vectors: the same sums as with the matrices
    // cast to Jets, in half the multiplications.)
    const Vec3 corrected_p = delta_p_.cast<T>() + dp_dba_ * dba + dp_dbg_ * dbg;
    const Vec3 corrected_v = delta_v_.cast<T>() + dv_dba_ * dba + dv_dbg_ * dbg;
    const Vec3 half_theta = T(0.5) * (dq_dbg_ * dbg);
    const Eigen::Quaternion<T> correction(T(1.0), half_theta.x(), half_theta.y(), half_theta.z());
    const Eigen::Quaternion<T> corrected_q = delta_q_.cast<T>() * correction.normalized();
    const Vec3 g(T(0.0), T(0.0), T(gravity_));
    const T dt(dt_);
    const Eigen::Quaternion<T> q_i_inv = q_i.conjugate();
    Eigen::Matrix<T, 15, 1> r;
    // Eq. 15: position, rotation, velocity, bias random walks.
    r.template segment<3>(0) =
        q_i_inv * (p_j - p_i - v_i * dt + T(0.5) * g * dt * dt) - corrected_p;
    r.template segment<3>(3) = T(2.0) * (corrected_q.conjugate() * (q_i_inv * q_j)).vec();
    r.template segment<3>(6) = q_i_inv * (v_j - v_i + g * dt) - corrected_v;
    r.template segment<3>(9) = ba_j - ba_i;
    r.template segment<3>(12) = bg_j - bg_i;
    // out = whitening_ r, summed over the columns in order as Eigen's
    // product does, with each term a double times a Jet (not a Jet times a
    // Jet of the cast matrix: half the multiplications) and the zeros of the
    // triangular whitening skipped (adding them changes no value).
    Eigen::Map<Eigen::Matrix<T, 15, 1>> out(residual);
    out.setZero();
    for (int k = 0; k < 15; ++k)
      for (int i = 0; i < 15; ++i)
        if (whitening_(i, k) != 0.0) out[i] += r[k] * whitening_(i, k);
    return true;
  }

 private:
  double dt_, gravity_;
  Eigen::Vector3d delta_p_, delta_v_, accel_bias_, gyro_bias_;
  Eigen::Quaterniond delta_q_;
  Eigen::Matrix3d dp_dba_, dp_dbg_, dq_dbg_, dv_dba_, dv_dbg_;
  Matrix15d whitening_;
};

class ImuPreintegrationFactor final : public FactorType {
 public:
  std::vector<StateKind> state_kinds() const override {
    return {StateKind::kPose, StateKind::kSpeedBias, StateKind::kPose, StateKind::kSpeedBias};
  }
  int measurement_size() const override { return ImuPreintegrationMeasurement::kSize; }
  int residual_size() const override { return 15; }
  std::unique_ptr<ceres::CostFunction> create_cost(const FactorRecord& record) const override;
};

}  // namespace fmc
