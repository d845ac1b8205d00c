#include "graph/solver/marginalization.hpp"

#include <Eigen/Eigenvalues>
#include <map>

#include "core/error.hpp"

namespace fmc {

namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Pseudo-inverse of a symmetric positive semi-definite matrix, dropping
// eigenvalues below `eps` times the largest.
Eigen::MatrixXd pseudo_inverse(const Eigen::MatrixXd& A, double eps = 1e-10) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (A + A.transpose()));
  const double largest = std::max(es.eigenvalues().maxCoeff(), 1e-300);
  Eigen::VectorXd inverse = es.eigenvalues();
  for (int i = 0; i < inverse.size(); ++i)
    inverse[i] = inverse[i] > eps * largest ? 1.0 / inverse[i] : 0.0;
  return es.eigenvectors() * inverse.asDiagonal() * es.eigenvectors().transpose();
}

// Tangent layout of the blocks: kept ones first, then the dropped.
struct TangentLayout {
  std::map<const double*, std::pair<int, int>> at;  // values -> (offset, tangent)
  std::map<const double*, const MarginalizationBlock*> block;
  int kept_size = 0, total = 0;
};

// The layout, and the kept blocks with their linearisation points in `out`.
TangentLayout tangent_layout(const std::vector<MarginalizationBlock>& blocks,
                             Marginalization* out) {
  TangentLayout l;
  for (const bool drop : {false, true}) {
    for (const auto& b : blocks) {
      if (b.drop != drop) continue;
      const int tangent = b.kind.tangent_size;
      l.at[b.values] = {l.total, tangent};
      l.block[b.values] = &b;
      l.total += tangent;
      if (!drop) {
        out->measurement.linearization_points.emplace_back(b.values,
                                                           b.values + b.kind.parameter_size);
        out->kept.push_back(b.values);
        out->kinds.push_back(b.kind);
        l.kept_size += tangent;
      }
    }
  }
  return l;
}

// Adds one term's J^T J and J^T r (tangent Jacobians at the estimate,
// robustly reweighted) to H and g.
void accumulate(const MarginalizationTerm& term, const TangentLayout& layout, Eigen::MatrixXd& H,
                Eigen::VectorXd& g) {
  const int m = term.cost->num_residuals();
  const auto& sizes = term.cost->parameter_block_sizes();
  std::vector<RowMajor> ambient(sizes.size());
  std::vector<double*> jacobian_ptrs(sizes.size());
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    ambient[i].resize(m, sizes[i]);
    jacobian_ptrs[i] = ambient[i].data();
  }
  Eigen::VectorXd r(m);
  if (!term.cost->Evaluate(term.parameters.data(), r.data(), jacobian_ptrs.data()))
    throw Error("marginalisation: a factor could not be evaluated at the estimate");
  // Robust loss: first-order reweighting by sqrt(rho'(|r|^2)).
  double scale = 1.0;
  if (term.loss != nullptr) {
    double rho[3];
    term.loss->Evaluate(r.squaredNorm(), rho);
    scale = std::sqrt(std::max(rho[1], 0.0));
  }
  r *= scale;
  // Per-block Jacobians in the tangent; H and g are accumulated block by
  // block (a dense m x total Jacobian per term would dominate the cost).
  std::vector<Eigen::MatrixXd> tangent_jacobians(sizes.size());
  std::vector<std::pair<int, int>> offsets(sizes.size());
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    const auto it = layout.at.find(term.parameters[i]);
    if (it == layout.at.end()) throw Error("marginalisation: a factor uses an unlisted block");
    offsets[i] = it->second;
    const int tangent = it->second.second;
    const MarginalizationBlock& b = *layout.block.at(term.parameters[i]);
    RowMajor plus(b.kind.parameter_size, tangent);
    if (b.kind.manifold) {
      b.kind.manifold->PlusJacobian(b.values, plus.data());
    } else {
      plus.setIdentity();
    }
    tangent_jacobians[i] = scale * ambient[i] * plus;
  }
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    const auto [oi, ti] = offsets[i];
    g.segment(oi, ti) += tangent_jacobians[i].transpose() * r;
    for (std::size_t j = 0; j < sizes.size(); ++j) {
      const auto [oj, tj] = offsets[j];
      H.block(oi, oj, ti, tj) += tangent_jacobians[i].transpose() * tangent_jacobians[j];
    }
  }
}

// H* and b* of the kept blocks (the Schur complement of the dropped ones).
void schur_complement(const TangentLayout& layout, const Eigen::MatrixXd& H,
                      const Eigen::VectorXd& g, Eigen::MatrixXd* H_star_out,
                      Eigen::VectorXd* g_star_out) {
  const int kept_size = layout.kept_size, total = layout.total;
  // Dropped tangent dimensions coupled to no other dropped dimension (a
  // landmark's inverse depth) are eliminated first, one scalar pivot each;
  // what remains of the dropped block (the oldest keyframe) by pseudo-inverse.
  // Sequential elimination gives the same Schur complement as the joint one.
  std::vector<bool> candidate(static_cast<std::size_t>(total), false);
  for (const auto& [values, at] : layout.at) {
    if (at.first >= kept_size && at.second == 1)
      candidate[static_cast<std::size_t>(at.first)] = true;
  }
  std::vector<int> scalar, rest;
  for (int i = kept_size; i < total; ++i) {
    bool isolated = candidate[static_cast<std::size_t>(i)];
    for (int j = kept_size; j < total && isolated; ++j)
      isolated = i == j || !candidate[static_cast<std::size_t>(j)] || H(i, j) == 0.0;
    (isolated ? scalar : rest).push_back(i);
  }
  std::vector<int> remaining;  // kept, then the coupled dropped dimensions
  for (int i = 0; i < kept_size; ++i) remaining.push_back(i);
  remaining.insert(remaining.end(), rest.begin(), rest.end());
  const int n = static_cast<int>(remaining.size());
  Eigen::MatrixXd H_r(n, n);
  Eigen::VectorXd g_r(n);
  for (int a = 0; a < n; ++a) {
    g_r[a] = g[remaining[a]];
    for (int b = 0; b < n; ++b) H_r(a, b) = H(remaining[a], remaining[b]);
  }
  for (const int m : scalar) {
    const double pivot = H(m, m);
    if (!(pivot > 1e-12)) continue;
    Eigen::VectorXd h(n);
    for (int a = 0; a < n; ++a) h[a] = H(remaining[a], m);
    H_r.noalias() -= h * (h.transpose() / pivot);
    g_r -= h * (g[m] / pivot);
  }
  Eigen::MatrixXd H_star = H_r.topLeftCorner(kept_size, kept_size);
  Eigen::VectorXd g_star = g_r.head(kept_size);
  const int coupled = n - kept_size;
  if (coupled > 0) {
    const Eigen::MatrixXd H_mm_inverse = pseudo_inverse(H_r.bottomRightCorner(coupled, coupled));
    const Eigen::MatrixXd H_km = H_r.topRightCorner(kept_size, coupled);
    H_star -= H_km * H_mm_inverse * H_km.transpose();
    g_star -= H_km * H_mm_inverse * g_r.tail(coupled);
  }
  *H_star_out = std::move(H_star);
  *g_star_out = std::move(g_star);
}

}  // namespace

Marginalization marginalize(const std::vector<MarginalizationTerm>& terms,
                            const std::vector<MarginalizationBlock>& blocks) {
  Marginalization out;
  const TangentLayout layout = tangent_layout(blocks, &out);
  const int kept_size = layout.kept_size;
  if (kept_size == 0) throw Error("marginalisation: no state is kept");
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(layout.total, layout.total);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(layout.total);
  for (const auto& term : terms) accumulate(term, layout, H, g);
  Eigen::MatrixXd H_star;
  Eigen::VectorXd g_star;
  schur_complement(layout, H, g, &H_star, &g_star);
  out.information = 0.5 * (H_star + H_star.transpose());
  // H* = V S V^T: J = sqrt(S) V^T, r0 = sqrt(S)^-1 V^T b* over the kept rank.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(out.information);
  const double largest = std::max(es.eigenvalues().maxCoeff(), 1e-300);
  std::vector<int> rank;
  for (int i = 0; i < kept_size; ++i) {
    if (es.eigenvalues()[i] > 1e-10 * largest) rank.push_back(i);
  }
  Eigen::MatrixXd& J = out.measurement.jacobian;
  Eigen::VectorXd& r0 = out.measurement.residual;
  J.resize(static_cast<int>(rank.size()), kept_size);
  r0.resize(static_cast<int>(rank.size()));
  for (std::size_t k = 0; k < rank.size(); ++k) {
    const double s = std::sqrt(es.eigenvalues()[rank[k]]);
    const Eigen::VectorXd v = es.eigenvectors().col(rank[k]);
    J.row(static_cast<int>(k)) = s * v.transpose();
    r0[static_cast<int>(k)] = v.dot(g_star) / s;
  }
  return out;
}

}  // namespace fmc
