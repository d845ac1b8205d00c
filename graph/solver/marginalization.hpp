// Marginalisation for the sliding window (paper Sec. 3.2.3, Eq. 14's prior
// {r_p, H_p}): the factors touching the states to drop are linearised at the
// current estimate, their information H and gradient b over [kept; dropped]
// tangents reduced by the Schur complement
//   H* = H_kk - H_km H_mm^-1 H_mk,   b* = b_k - H_km H_mm^-1 b_m,
// and H* = J^T J, b* = J^T r0 give the prior on the kept states
//   r(x) = r0 + J (x [-] x0)
// with [-] each block's manifold Minus (Euclidean where it has none): the
// registered factor type marginalization_prior.
#pragma once

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include <Eigen/Core>
#include <vector>

#include "factors/marginalization_prior.hpp"

namespace fmc {

// A residual block to be linearised: cost, optional loss, its parameter blocks.
struct MarginalizationTerm {
  const ceres::CostFunction* cost = nullptr;
  const ceres::LossFunction* loss = nullptr;
  std::vector<double*> parameters;
};

struct MarginalizationBlock {
  double* values = nullptr;
  StateKind kind;
  bool drop = false;  // marginalise this block
};

// The prior on the kept blocks, as the measurement of a marginalization_prior
// record (factors/marginalization_prior.hpp) on `kept` (of `kinds`).
struct Marginalization {
  std::vector<double*> kept;  // the blocks with drop == false, in the given order
  std::vector<StateKind> kinds;
  MarginalizationPriorMeasurement measurement;
  Eigen::MatrixXd information;  // H* over the kept tangents
};

// `blocks` lists every parameter block the terms use (each once). Throws
// fmc::Error when no block is kept or a term cannot be evaluated.
Marginalization marginalize(const std::vector<MarginalizationTerm>& terms,
                            const std::vector<MarginalizationBlock>& blocks);

}  // namespace fmc
