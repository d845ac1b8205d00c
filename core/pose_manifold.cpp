#include "core/pose_manifold.hpp"

#include <algorithm>

namespace fmc {

bool PoseManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  for (int i = 0; i < 3; ++i) x_plus_delta[i] = x[i] + delta[i];
  return rotation_.Plus(x + 3, delta + 3, x_plus_delta + 3);
}

bool PoseManifold::PlusJacobian(const double* x, double* jacobian) const {
  // Row-major 7 x 6: identity for the position, the quaternion's 4 x 3 block.
  std::fill(jacobian, jacobian + 42, 0.0);
  for (int i = 0; i < 3; ++i) jacobian[i * 6 + i] = 1.0;
  double block[12];
  if (!rotation_.PlusJacobian(x + 3, block)) return false;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 3; ++c) jacobian[(3 + r) * 6 + 3 + c] = block[r * 3 + c];
  }
  return true;
}

bool PoseManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  for (int i = 0; i < 3; ++i) y_minus_x[i] = y[i] - x[i];
  return rotation_.Minus(y + 3, x + 3, y_minus_x + 3);
}

bool PoseManifold::MinusJacobian(const double* x, double* jacobian) const {
  // Row-major 6 x 7.
  std::fill(jacobian, jacobian + 42, 0.0);
  for (int i = 0; i < 3; ++i) jacobian[i * 7 + i] = 1.0;
  double block[12];
  if (!rotation_.MinusJacobian(x + 3, block)) return false;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) jacobian[(3 + r) * 7 + 3 + c] = block[r * 4 + c];
  }
  return true;
}

}  // namespace fmc
