// Residuals of the block-triangular solver: from the stored blocks of P (full solve), or with
// a sparse A and a dense P (fallback, partial steady state). docs/conventions.md norms.
#include <cmath>
#include <vector>

#include "covprop/solvers/internal/block_triangular_kernels.hpp"
#include "covprop/solvers/internal/block_triangular_substitution.hpp"
#include "covprop/solvers/internal/matrix_ref.hpp"

namespace covprop::internal {

using Eigen::Index;

// Continuous R = Q + G + G^T with G = A P; discrete R = Q + A V - P with V = P A^T. Both
// G and A V are supported on the block pattern of P (the closure), which every product is
// checked against, so the norm of R over the pattern is the norm of the whole residual.
bool BlockBackSubstitution::Residual(const Eigen::Ref<const Matrix>& Q, const Nonzeros& q_nz, double* residual) {
  const int n = s_.n;
  if (n == 0) {
    *residual = 0.0;
    return true;
  }
  const bool cont = Continuous();
  std::vector<int> slot(K_, -1), stamp(K_, -1);
  std::vector<double> G(v_values_.size(), 0.0), H;  // one block per partners entry
  if (!cont) H.assign(v_values_.size(), 0.0);
  bool ok = true;
  // Out += A_ik X for i in {k} + U(k), i <= limit (X: m_k x m_j, target entries in column j).
  auto push = [&](int k, int j, const View& X, int limit, std::vector<double>* out) {
    const int mk = Size(k), mj = Size(j);
    if (k <= limit)
      AddProduct(mk, mj, mk, 1.0, diag_A_.data() + diag_offset_[k], mk, false, X.data, X.ld,
                 X.t, out->data() + v_offset_[slot[k]], mk);
    for (int d = driven_start_[k]; d < driven_start_[k + 1]; ++d) {
      const int i = driven_block_[d];
      if (i > limit) break;
      if (stamp[i] != j) {
        ok = false;
        return;
      }
      AddProduct(Size(i), mj, mk, 1.0, couple_A_.data() + couple_offset_[driven_entry_[d]],
                 Size(i), false, X.data, X.ld, X.t, out->data() + v_offset_[slot[i]], Size(i));
    }
  };
  for (int j = 0; j < K_ && ok; ++j) {
    const int mj = Size(j);
    for (int e = partner_start_[j]; e < partner_start_[j + 1]; ++e) {
      slot[partner_block_[e]] = e;
      stamp[partner_block_[e]] = j;
    }
    if (cont) {
      for (int e = partner_start_[j]; e < partner_start_[j + 1] && ok; ++e) {
        const int k = partner_block_[e];
        push(k, j, PView(e, k), K_, &G);  // G_ij += A_ik P_kj
      }
      continue;
    }
    // V_kj = sum_{l in {j} + D(j)} P_kl A_jl^T.
    for (int c = couple_start_[j] - 1; c < couple_start_[j + 1] && ok; ++c) {
      const int l = c < couple_start_[j] ? j : couple_block_[c], ml = Size(l);
      const double* Ajl = c < couple_start_[j] ? diag_A_.data() + diag_offset_[j]
                                               : couple_A_.data() + couple_offset_[c];
      for (int e2 = partner_start_[l]; e2 < partner_start_[l + 1]; ++e2) {
        const int k = partner_block_[e2];
        if (stamp[k] != j) {
          ok = false;
          break;
        }
        const View Pkl = PView(e2, k);
        AddProduct(Size(k), mj, ml, 1.0, Pkl.data, Pkl.ld, Pkl.t, Ajl, mj, true,
                   G.data() + v_offset_[slot[k]], Size(k));
      }
    }
    for (int e = partner_start_[j]; e < partner_start_[j + 1] && ok; ++e) {
      const int k = partner_block_[e];
      push(k, j, View{G.data() + v_offset_[e], Size(k), false}, j, &H);  // (A V)_ij
    }
  }
  if (!ok) return false;
  double r2 = 0, p2 = 0;
  for (int p = 0; p < num_pairs(); ++p) {
    const int i = pair_i_[p], j = pair_j_[p], mi = Size(i), mj = Size(j);
    const double w = i == j ? 1.0 : 2.0;  // the mirrored block counts too
    const double* X = values_.data() + pair_offset_[p];
    const double* Gij = G.data() + v_offset_[pair_entry_ij_[p]];
    const double* Gji = G.data() + v_offset_[pair_entry_ji_[p]];
    const double* Hij = cont ? nullptr : H.data() + v_offset_[pair_entry_ij_[p]];
    double rs = 0, ps = 0;
    for (int c = 0; c < mj; ++c)
      for (int r = 0; r < mi; ++r) {
        const double q = Q(s_.permutation[Start(i) + r], s_.permutation[Start(j) + c]);
        const double x = X[r + c * mi];
        const double v = cont ? q + Gij[r + c * mi] + Gji[c + r * mj] : q + Hij[r + c * mi] - x;
        rs += v * v;
        ps += x * x;
      }
    r2 += w * rs;
    p2 += w * ps;
  }
  double a2 = 0, q2 = 0;
  for (double v : a_nz_.val) a2 += v * v;
  for (double v : q_nz.val) q2 += v * v;
  const double na = std::sqrt(a2), np = std::sqrt(p2), nq = std::sqrt(q2), nr = std::sqrt(r2);
  const double denom = cont ? 2.0 * na * np + nq : na * na * np + np + nq;
  *residual = denom > 0 ? nr / denom : nr;
  return true;
}

Eigen::SparseMatrix<double> SparseOf(const Matrix& A, const SparsityPattern& pat) {
  const Index n = A.rows();
  Eigen::SparseMatrix<double> S(n, n);
  S.reserve(static_cast<Index>(pat.row.size()));
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(pat.row.size());
  for (Index c = 0; c < n; ++c)
    for (int q = pat.col_start[c]; q < pat.col_start[c + 1]; ++q)
      t.emplace_back(pat.row[q], c, A(pat.row[q], c));
  S.setFromTriplets(t.begin(), t.end());
  return S;
}

double SparseResidual(EquationKind kind, const Eigen::SparseMatrix<double>& S,
                      const Eigen::Ref<const Matrix>& Q, const Matrix& P) {
  if (S.rows() == 0) return 0.0;
  const Matrix W = S * P;  // A P
  Matrix R = Q;
  if (kind == EquationKind::kContinuous) {
    R += W;
    R += W.transpose();
  } else {
    R.noalias() += (S * W.transpose()).transpose();  // A P A^T = (A (A P)^T)^T
    R -= P;
  }
  const double na = S.norm(), nr = R.norm(), np = P.norm(), nq = FrobeniusNorm(Q);
  const double denom =
      kind == EquationKind::kContinuous ? 2.0 * na * np + nq : na * na * np + np + nq;
  return denom > 0 ? nr / denom : nr;
}

double MaskedSparseResidual(EquationKind kind, const Matrix& A, const SparsityPattern& pat,
                            const Matrix& Q, const Matrix& P,
                            const Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic>& mask) {
  const Index n = A.rows();
  if (n == 0) return 0.0;
  const Eigen::SparseMatrix<double> S = SparseOf(A, pat);
  const Matrix W = S * P;  // A P
  Matrix R = Q;
  if (kind == EquationKind::kContinuous) {
    R += W;
    R += W.transpose();
  } else {
    R.noalias() += (S * W.transpose()).transpose();  // A P A^T = (A (A P)^T)^T
    R -= P;
  }
  // Restricted to the determined entries; A to the states they involve.
  std::vector<char> involved(n, 0);
  for (Index c = 0; c < n; ++c)
    for (Index r = 0; r < n; ++r)
      if (mask(r, c)) involved[r] = involved[c] = 1;
  double a2 = 0;
  for (Index c = 0; c < n; ++c)
    for (int q = pat.col_start[c]; q < pat.col_start[c + 1]; ++q)
      if (involved[c] && involved[pat.row[q]]) a2 += A(pat.row[q], c) * A(pat.row[q], c);
  const double na = std::sqrt(a2);
  const auto m = mask.cast<double>();
  const double nr = (R.array() * m).matrix().norm();
  const double np = (P.array() * m).matrix().norm();
  const double nq = (Q.array() * m).matrix().norm();
  const double denom =
      kind == EquationKind::kContinuous ? 2.0 * na * np + nq : na * na * np + np + nq;
  return denom > 0 ? nr / denom : nr;
}

}  // namespace covprop::internal
