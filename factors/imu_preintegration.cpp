#include "factors/imu_preintegration.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/so3.hpp"

namespace fmc {

ImuNoiseParameters imu_noise_from_kalibr(const ImuCalibration& c, double gravity) {
  ImuNoiseParameters n;
  n.accel_noise_density = c.accelerometer_noise_density;
  n.gyro_noise_density = c.gyroscope_noise_density;
  n.accel_random_walk = c.accelerometer_random_walk;
  n.gyro_random_walk = c.gyroscope_random_walk;
  n.gravity = gravity;
  return n;
}

ImuPreintegrator::ImuPreintegrator(const ImuNoiseParameters& noise,
                                   const Eigen::Vector3d& accel_bias,
                                   const Eigen::Vector3d& gyro_bias)
    : noise_(noise), accel_bias_(accel_bias), gyro_bias_(gyro_bias) {
  reset();
}

void ImuPreintegrator::reset() {
  dt_ = 0.0;
  delta_p_.setZero();
  delta_v_.setZero();
  delta_q_.setIdentity();
  jacobian_.setIdentity();
  covariance_.setZero();
}

void ImuPreintegrator::add(const ImuSample& sample) {
  if (!sample.gyro.allFinite() || !sample.accel.allFinite())
    throw InputError("IMU sample at " + std::to_string(sample.t) + " ns is not finite");
  if (!samples_.empty()) {
    if (sample.t <= samples_.back().t)
      throw InputError("IMU sample at " + std::to_string(sample.t) +
                       " ns is not after the previous one (" + std::to_string(samples_.back().t) +
                       " ns)");
    integrate(samples_.back(), sample);
  }
  samples_.push_back(sample);
}

void ImuPreintegrator::repropagate(const Eigen::Vector3d& accel_bias,
                                   const Eigen::Vector3d& gyro_bias) {
  accel_bias_ = accel_bias;
  gyro_bias_ = gyro_bias;
  reset();
  for (std::size_t k = 1; k < samples_.size(); ++k) integrate(samples_[k - 1], samples_[k]);
}

// One midpoint step (Eq. 6-8) and the error-state propagation
//   x_k+1 = F x_k + V n,  n = [n_a0, n_g0, n_a1, n_g1, n_ba, n_bg].
// A sample's white noise (discrete variance density^2 / dt) enters two
// midpoint steps with weight 1/2 each, fully correlated, which V's
// independent n_0, n_1 cannot express: they carry 2 density^2 / dt each so the
// accumulated variance is right (checked against Monte Carlo in the tests).
// The bias walks enter through V with dt: walk^2 / dt gives walk^2 dt per step.
void ImuPreintegrator::add_gap(TimeNs from, TimeNs to, const ImuNoiseParameters& gap_noise) {
  if (!(to > from)) throw Error("IMU preintegration: a gap must end after it starts");
  gaps_.push_back({from, to, gap_noise});
}

void ImuPreintegrator::integrate(const ImuSample& from, const ImuSample& to) {
  for (const Gap& gap : gaps_) {
    if (from.t < gap.from || to.t > gap.to) continue;
    // Inside a gap: steps of at most 5 ms along the straight line between the
    // two samples, each with its own draw of the gap's noise (one long step
    // would make position and velocity the same noise, a singular covariance).
    constexpr TimeNs kGapStep = 5'000'000;
    const TimeNs span = to.t - from.t;
    const TimeNs steps = std::max<TimeNs>(1, (span + kGapStep - 1) / kGapStep);
    ImuSample previous = from;
    for (TimeNs k = 1; k <= steps; ++k) {
      const ImuSample next = k == steps ? to : interpolate(from, to, from.t + span * k / steps);
      integrate_step(previous, next, gap.noise);
      previous = next;
    }
    return;
  }
  integrate_step(from, to, noise_);
}

void ImuPreintegrator::integrate_step(const ImuSample& from, const ImuSample& to,
                                      const ImuNoiseParameters& noise) {
  const double dt = ns_to_seconds(to.t - from.t);
  const Eigen::Vector3d w = 0.5 * (from.gyro + to.gyro) - gyro_bias_;
  const Eigen::Vector3d a0 = from.accel - accel_bias_, a1 = to.accel - accel_bias_;
  const Eigen::Matrix3d R0 = delta_q_.toRotationMatrix();
  const Eigen::Quaterniond q1 = (delta_q_ * exp_so3(w * dt)).normalized();
  const Eigen::Matrix3d R1 = q1.toRotationMatrix();
  const Eigen::Vector3d a = 0.5 * (R0 * a0 + R1 * a1);
  delta_p_ += delta_v_ * dt + 0.5 * a * dt * dt;
  delta_v_ += a * dt;
  delta_q_ = q1;
  dt_ += dt;

  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d W = hat(w), A0 = hat(a0), A1 = hat(a1);
  const Eigen::Matrix3d rot_step = I - W * dt;
  Matrix15d F = Matrix15d::Zero();
  F.block<3, 3>(0, 0) = I;
  F.block<3, 3>(0, 3) = -0.25 * R0 * A0 * dt * dt - 0.25 * R1 * A1 * rot_step * dt * dt;
  F.block<3, 3>(0, 6) = I * dt;
  F.block<3, 3>(0, 9) = -0.25 * (R0 + R1) * dt * dt;
  F.block<3, 3>(0, 12) = 0.25 * R1 * A1 * dt * dt * dt;
  F.block<3, 3>(3, 3) = rot_step;
  F.block<3, 3>(3, 12) = -I * dt;
  F.block<3, 3>(6, 3) = -0.5 * R0 * A0 * dt - 0.5 * R1 * A1 * rot_step * dt;
  F.block<3, 3>(6, 6) = I;
  F.block<3, 3>(6, 9) = -0.5 * (R0 + R1) * dt;
  F.block<3, 3>(6, 12) = 0.5 * R1 * A1 * dt * dt;
  F.block<3, 3>(9, 9) = I;
  F.block<3, 3>(12, 12) = I;
  Eigen::Matrix<double, 15, 18> V = Eigen::Matrix<double, 15, 18>::Zero();
  V.block<3, 3>(0, 0) = 0.25 * R0 * dt * dt;
  V.block<3, 3>(0, 3) = -0.125 * R1 * A1 * dt * dt * dt;
  V.block<3, 3>(0, 6) = 0.25 * R1 * dt * dt;
  V.block<3, 3>(0, 9) = V.block<3, 3>(0, 3);
  V.block<3, 3>(3, 3) = 0.5 * I * dt;
  V.block<3, 3>(3, 9) = 0.5 * I * dt;
  V.block<3, 3>(6, 0) = 0.5 * R0 * dt;
  V.block<3, 3>(6, 3) = -0.25 * R1 * A1 * dt * dt;
  V.block<3, 3>(6, 6) = 0.5 * R1 * dt;
  V.block<3, 3>(6, 9) = V.block<3, 3>(6, 3);
  V.block<3, 3>(9, 12) = I * dt;
  V.block<3, 3>(12, 15) = I * dt;
  Eigen::Matrix<double, 18, 1> q;
  const double na = 2.0 * noise.accel_noise_density * noise.accel_noise_density / dt;
  const double ng = 2.0 * noise.gyro_noise_density * noise.gyro_noise_density / dt;
  const double wa = noise.accel_random_walk * noise.accel_random_walk / dt;
  const double wg = noise.gyro_random_walk * noise.gyro_random_walk / dt;
  q << Eigen::Vector3d::Constant(na), Eigen::Vector3d::Constant(ng), Eigen::Vector3d::Constant(na),
      Eigen::Vector3d::Constant(ng), Eigen::Vector3d::Constant(wa), Eigen::Vector3d::Constant(wg);
  jacobian_ = F * jacobian_;
  covariance_ = F * covariance_ * F.transpose() + V * q.asDiagonal() * V.transpose();
}

namespace {

void append_matrix(std::vector<double>* out, const Eigen::Matrix3d& m) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out->push_back(m(r, c));
  }
}

Eigen::Matrix3d read_matrix(const std::vector<double>& m, std::size_t at) {
  Eigen::Matrix3d out;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out(r, c) = m[at + static_cast<std::size_t>(3 * r + c)];
  }
  return out;
}

}  // namespace

ImuPreintegrationMeasurement ImuPreintegrationMeasurement::of(const ImuPreintegrator& p) {
  ImuPreintegrationMeasurement m;
  m.dt = p.dt();
  m.delta_p = p.delta_p();
  m.delta_q = p.delta_q();
  m.delta_v = p.delta_v();
  const Matrix15d& J = p.jacobian();
  m.dp_dba = J.block<3, 3>(0, 9);
  m.dp_dbg = J.block<3, 3>(0, 12);
  m.dq_dbg = J.block<3, 3>(3, 12);
  m.dv_dba = J.block<3, 3>(6, 9);
  m.dv_dbg = J.block<3, 3>(6, 12);
  m.accel_bias = p.accel_bias();
  m.gyro_bias = p.gyro_bias();
  m.gravity = p.noise().gravity;
  return m;
}

std::vector<double> ImuPreintegrationMeasurement::encode() const {
  std::vector<double> m = {dt};
  for (int i = 0; i < 3; ++i) m.push_back(delta_p[i]);
  m.insert(m.end(), {delta_q.x(), delta_q.y(), delta_q.z(), delta_q.w()});
  for (int i = 0; i < 3; ++i) m.push_back(delta_v[i]);
  for (const Eigen::Matrix3d* J : {&dp_dba, &dp_dbg, &dq_dbg, &dv_dba, &dv_dbg})
    append_matrix(&m, *J);
  for (int i = 0; i < 3; ++i) m.push_back(accel_bias[i]);
  for (int i = 0; i < 3; ++i) m.push_back(gyro_bias[i]);
  m.push_back(gravity);
  return m;
}

ImuPreintegrationMeasurement ImuPreintegrationMeasurement::decode(const std::vector<double>& m) {
  ImuPreintegrationMeasurement out;
  out.dt = m[0];
  out.delta_p = Eigen::Vector3d(m[1], m[2], m[3]);
  out.delta_q = Eigen::Quaterniond(m[7], m[4], m[5], m[6]);
  out.delta_v = Eigen::Vector3d(m[8], m[9], m[10]);
  out.dp_dba = read_matrix(m, 11);
  out.dp_dbg = read_matrix(m, 20);
  out.dq_dbg = read_matrix(m, 29);
  out.dv_dba = read_matrix(m, 38);
  out.dv_dbg = read_matrix(m, 47);
  out.accel_bias = Eigen::Vector3d(m[56], m[57], m[58]);
  out.gyro_bias = Eigen::Vector3d(m[59], m[60], m[61]);
  out.gravity = m[62];
  return out;
}

std::vector<double> imu_preintegration_sqrt_information(const ImuPreintegrator& p) {
  // Information = covariance^-1 = L L^T; S = L^T is upper triangular.
  const Matrix15d information =
      p.covariance().ldlt().solve(Matrix15d::Identity()).selfadjointView<Eigen::Upper>();
  const Eigen::LLT<Matrix15d> llt(0.5 * (information + information.transpose()));
  if (llt.info() != Eigen::Success)
    throw Error("IMU preintegration covariance is not positive definite (dt " +
                std::to_string(p.dt()) + " s): are the noise densities zero?");
  const Matrix15d S = llt.matrixL().transpose();
  std::vector<double> out(225);
  Eigen::Map<Eigen::Matrix<double, 15, 15, Eigen::RowMajor>>(out.data()) = S;
  return out;
}

ImuPreintegrationResidual::ImuPreintegrationResidual(const ImuPreintegrationMeasurement& m,
                                                     const Matrix15d& whitening)
    : dt_(m.dt),
      gravity_(m.gravity),
      delta_p_(m.delta_p),
      delta_v_(m.delta_v),
      accel_bias_(m.accel_bias),
      gyro_bias_(m.gyro_bias),
      delta_q_(m.delta_q),
      dp_dba_(m.dp_dba),
      dp_dbg_(m.dp_dbg),
      dq_dbg_(m.dq_dbg),
      dv_dba_(m.dv_dba),
      dv_dbg_(m.dv_dbg),
      whitening_(whitening) {
  delta_q_.normalize();
}

std::unique_ptr<ceres::CostFunction> ImuPreintegrationFactor::create_cost(
    const FactorRecord& record) const {
  validate_record(*this, record);
  if (!(record.measurement[0] > 0.0))
    throw Error("imu_preintegration: dt " + std::to_string(record.measurement[0]) +
                " s is not positive");
  return std::make_unique<ceres::AutoDiffCostFunction<ImuPreintegrationResidual, 15, 7, 9, 7, 9>>(
      new ImuPreintegrationResidual(ImuPreintegrationMeasurement::decode(record.measurement),
                                    whitening_matrix<15>(record)));
}

}  // namespace fmc
