/// \file
/// Residuals of a low-rank solution X = Z Z^T (low_rank.hpp): the exact Frobenius norm from a
/// QR factorization of [A Z, E Z, B], the contract relative residual, and what the ADI solver
/// reports for its result.

#include "covprop/solvers/low_rank.hpp"
#include "covprop/core/error.hpp"

#include <algorithm>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "covprop/solvers/internal/lr_adi_solver.hpp"
#include "covprop/solvers/internal/lr_qr.hpp"

namespace covprop {

using internal::lr::AdviseHugePages;
using internal::lr::Denominator;

double LowRankResidualNorm(EquationKind kind, const SparseMatrix& A, const Matrix& B,
                           const Matrix& Z, const SparseMatrix* E) {
  const Eigen::Index n = A.rows(), r = Z.cols(), m = B.cols();
  if (A.cols() != n || B.rows() != n || Z.rows() != n || (E && (E->rows() != n || E->cols() != n)))
    throw InputError("LowRankResidualNorm: dimension mismatch");
  const Eigen::Index c = 2 * r + m;
  Matrix U(n, c);
  AdviseHugePages(U.data(), U.size());
  internal::lr::SparseTimesDense(A, Z, U.leftCols(r));
  if (E) {
    internal::lr::SparseTimesDense(*E, Z, U.middleCols(r, r));
  } else {
    U.middleCols(r, r) = Z;
  }
  U.rightCols(m) = B;
  // T: the c x c upper triangle of U = Q T (rows beyond n are zero when c > n).
  Matrix T;
  if (!internal::lr::HouseholderTriangle(&U, &T))
    return std::numeric_limits<double>::quiet_NaN();  // a residual we cannot form
  const auto T1 = T.leftCols(r), T2 = T.middleCols(r, r), T3 = T.rightCols(m);
  Matrix S = T3 * T3.transpose();
  if (kind == EquationKind::kContinuous) {
    const Matrix X = T1 * T2.transpose();
    S += X + X.transpose();
  } else {
    S.noalias() += T1 * T1.transpose();
    S.noalias() -= T2 * T2.transpose();
  }
  return S.norm();
}

double LowRankRelativeResidual(EquationKind kind, const SparseMatrix& A, const Matrix& B,
                               const Matrix& Z, const SparseMatrix* E) {
  const double res = LowRankResidualNorm(kind, A, B, Z, E);
  const double den = Denominator(kind, A.norm(), E ? E->norm() : 1.0,
                                 (Z.transpose() * Z).norm(), (B.transpose() * B).norm());
  return den > 0 ? res / den : res;
}

namespace internal::lr {

void AdiSolver::ReportResidual(const Matrix& Z, double est, double pnorm, double pnorm_out) {
  const auto t0 = Clock::now();
  const double den_out = Denominator(kind_, na_, ne_, pnorm_out, nq_);
  if (opt_.exact_residual) {
    const double r = LowRankResidualNorm(kind_, A0_, B0_, Z, E0_);
    s_.relative_residual = den_out > 0 ? r / den_out : r;
    s_.rhs_relative_residual = nq_ > 0 ? r / nq_ : r;
    s_.exact_residual = true;
    if ((opt_.contract_residual ? s_.relative_residual : s_.rhs_relative_residual) >
        opt_.tolerance)
      s_.warnings.push_back("the exact residual " +
                            Num(opt_.contract_residual ? s_.relative_residual
                                                       : s_.rhs_relative_residual) +
                            " exceeds the tolerance although the ADI estimate " + Num(est) +
                            " met it (rounding)");
  } else {
    // ADI estimate (before compression; compression adds at most fraction * tolerance).
    const double wres = opt_.contract_residual ? est * Denominator(kind_, na_, ne_, pnorm, nq_)
                                               : est * nq_;
    s_.relative_residual = den_out > 0 ? wres / den_out : wres;
    s_.rhs_relative_residual = nq_ > 0 ? wres / nq_ : wres;
  }
  s_.seconds_residual = Since(t0);
}

}  // namespace internal::lr

}  // namespace covprop
