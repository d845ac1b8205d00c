// A factor is a record: which states it ties, its measurement, its square-root
// information and weight, and the group whose loss and weight policy apply.
// The record builds its Ceres cost on demand (FactorType::create_cost), so a
// graph can be saved, replayed and edited without touching code.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/time.hpp"
#include "factors/state_kind.hpp"

namespace fmc {

using StateKey = std::uint64_t;

struct FactorRecord {
  std::string type;    // registered factor type, e.g. "relative_pose"
  std::string source;  // measurement source, e.g. "svio", "atm"
  std::string group;   // factor group: its loss and weight policy apply
  TimeNs stamp = 0;
  std::vector<StateKey> keys;
  std::vector<double> measurement;
  // Row-major residual_size x residual_size upper-triangular S with
  // S^T S = information; the cost whitens residuals as S * r.
  std::vector<double> sqrt_information;
  // Multiplies the information before the robust loss: the whitened residual
  // is sqrt(weight) * S * r. (The group weight, Eq. 23's omega, scales the
  // robustified cost instead.)
  double weight = 1.0;
};

}  // namespace fmc
