// The relative residual of docs/conventions.md for a dense P (RelativeResidual, lyapunov.hpp),
// with a half-product path for symmetric Q and P.
#include "covprop/solvers/lyapunov.hpp"

#include <algorithm>
#include <cmath>

#include "covprop/core/internal/validation.hpp"
#include "covprop/solvers/internal/huge_pages.hpp"
#include "covprop/solvers/internal/lyapunov_impl.hpp"
#include "covprop/solvers/internal/symmetric_products.hpp"

namespace covprop {

using Eigen::Index;

namespace {

// Frobenius norm of R = Q + W + W^T (continuous, W = A P) or R = Q + S - P (discrete,
// S = W A^T), for exactly symmetric Q and P, without forming R: R is symmetric, so the upper
// triangle counts twice off the diagonal. The discrete S is formed by column panels on and
// above the diagonal (one dgemm each, ~60% of the full product) in a small panel buffer.
double SymmetricResidualNorm(bool continuous, const Matrix& A, const internal::ConstMatrixRef& Q,
                             const Matrix& P, Matrix* work) {
  const Index n = A.rows();
  internal::ResizeUninitialized(work, n, n);
  work->noalias() = A * P;
  const Matrix& W = *work;
  double off = 0.0, diag = 0.0;
  if (continuous) {
    constexpr Index kTile = 64;  // a tile of W and its mirror stay in cache
    for (Index jb = 0; jb < n; jb += kTile)
      for (Index ib = 0; ib <= jb; ib += kTile) {
        const Index je = std::min(n, jb + kTile), ie = std::min(n, ib + kTile);
        for (Index j = jb; j < je; ++j)
          for (Index i = ib; i < std::min(ie, j + 1); ++i) {
            const double r = Q(i, j) + W(i, j) + W(j, i);
            (i == j ? diag : off) += r * r;
          }
      }
  } else {
    const Index panel = std::min<Index>(n, 192);
    Matrix S(n, panel);
    for (Index j = 0; j < n; j += panel) {
      const Index w = std::min(panel, n - j), rows = j + w;
      S.topLeftCorner(rows, w).noalias() = W.topRows(rows) * A.middleRows(j, w).transpose();
      for (Index q = 0; q < w; ++q) {
        const Index c = j + q;
        for (Index i = 0; i <= c; ++i) {
          const double r = Q(i, c) + S(i, q) - P(i, c);
          (i == c ? diag : off) += r * r;
        }
      }
    }
  }
  return std::sqrt(2.0 * off + diag);
}

}  // namespace

double RelativeResidual(EquationKind kind, const Matrix& A, const Matrix& Q, const Matrix& P,
                        const Matrix* E) {
  Matrix work;
  return internal::RelativeResidual(kind, A, Q, P, E, &work);
}

namespace internal {

double RelativeResidual(EquationKind kind, const Matrix& A, const ConstMatrixRef& Q,
                        const Matrix& P, const Matrix* E, Matrix* work) {
  const double na = A.norm(), np = P.norm(), nq = FrobeniusNorm(Q);
  // For a symmetric P the two halves of the continuous operator are transposes of each other,
  // and the discrete A P A^T is symmetric: half of the products suffice.
  const bool symmetric = IsExactlySymmetric(P);
  if (!E && symmetric && IsExactlySymmetric(Q)) {
    const double denom = kind == EquationKind::kContinuous ? 2.0 * na * np + nq
                                                           : na * na * np + np + nq;
    const double r = SymmetricResidualNorm(kind == EquationKind::kContinuous, A, Q, P, work);
    return denom > 0 ? r / denom : r;
  }
  Matrix R = Q;
  double denom;
  if (kind == EquationKind::kContinuous) {
    if (symmetric) {
      Matrix W = A * P;
      if (E) W = W * E->transpose();
      R += W;
      R += W.transpose();
    } else if (E) {
      const Matrix AP = A * P;
      const Matrix EP = *E * P;
      R.noalias() += AP * E->transpose();
      R.noalias() += EP * A.transpose();
    } else {
      R.noalias() += A * P;
      R.noalias() += P * A.transpose();
    }
    denom = 2.0 * na * (E ? E->norm() : 1.0) * np + nq;
  } else {
    auto add_sandwich = [&](const Matrix& M, double sign) {  // R += sign M P M^T
      const Matrix W = M * P;
      if (symmetric) {
        Matrix S;
        internal::SymmetricProductXYt(W, M, &S);
        R += sign * S;
      } else {
        R.noalias() += sign * (W * M.transpose());
      }
    };
    add_sandwich(A, 1.0);
    if (E) {
      add_sandwich(*E, -1.0);
      const double ne = E->norm();
      denom = na * na * np + ne * ne * np + nq;
    } else {
      R -= P;
      denom = na * na * np + np + nq;
    }
  }
  return denom > 0 ? R.norm() / denom : R.norm();
}

}  // namespace internal

}  // namespace covprop
