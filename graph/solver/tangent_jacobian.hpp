// The Jacobian of a Ceres problem with respect to its parameter blocks'
// tangent spaces (Problem::Evaluate, robust losses applied), as an Eigen
// row-major sparse matrix: what a covariance ((J^T J)^-1) or a redundancy
// (the hat matrix) is computed from.
#pragma once

#include <ceres/crs_matrix.h>
#include <ceres/problem.h>

#include <Eigen/SparseCore>
#include <optional>

namespace fmc {

using RowMajorSparse = Eigen::SparseMatrix<double, Eigen::RowMajor>;

// nullopt when the problem cannot be evaluated where its states are.
inline std::optional<RowMajorSparse> tangent_jacobian(
    ceres::Problem& problem, const ceres::Problem::EvaluateOptions& evaluate) {
  ceres::CRSMatrix crs;
  if (!problem.Evaluate(evaluate, nullptr, nullptr, nullptr, &crs)) return std::nullopt;
  return RowMajorSparse(Eigen::Map<const RowMajorSparse>(
      crs.num_rows, crs.num_cols, static_cast<int>(crs.values.size()), crs.rows.data(),
      crs.cols.data(), crs.values.data()));
}

}  // namespace fmc
