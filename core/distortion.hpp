// Kalibr's distortion models on normalized coordinates, templated so Ceres
// autodiff cost functions and CameraModel share one implementation:
// radtan (k1, k2, p1, p2) and equidistant (k1..k4, on theta = atan(r)).
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "core/calibration.hpp"

namespace fmc {

template <typename T>
Eigen::Matrix<T, 2, 1> apply_distortion(DistortionModel model, const Eigen::Vector4d& k,
                                        const Eigen::Matrix<T, 2, 1>& u) {
  using std::atan;
  using std::sqrt;
  const T x = u.x(), y = u.y();
  if (model == DistortionModel::kRadtan) {
    const T r2 = x * x + y * y;
    const T radial = T(1.0) + k[0] * r2 + k[1] * r2 * r2;
    return {x * radial + T(2.0 * k[2]) * x * y + k[3] * (r2 + T(2.0) * x * x),
            y * radial + k[2] * (r2 + T(2.0) * y * y) + T(2.0 * k[3]) * x * y};
  }
  if (model == DistortionModel::kEquidistant) {
    const T r2 = x * x + y * y;
    if (r2 < T(1e-24)) return u;
    const T r = sqrt(r2);
    const T theta = atan(r);
    const T t2 = theta * theta;
    const T theta_d = theta * (T(1.0) + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
    return u * (theta_d / r);
  }
  return u;
}

}  // namespace fmc
