/// \file
/// Residuals of a low-rank solution X = Z Z^T (low_rank.hpp): the exact Frobenius norm from a
/// QR factorization of [A Z, E Z, B], the contract relative residual, and what the ADI solver
/// reports for its result.

#include "covprop/solvers/low_rank.hpp"
#include "covprop/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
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

double AdiSolver::IdentityResidualNorm(const Matrix& Z, const Matrix& D,
                                       double* discrepancy) const {
  const Eigen::Index n = Z.rows(), m = w_final_.cols(), d = D.cols();
  const SparseMatrix* E = E0_;
  // R_id = W W^T - (A D (E D)^T + E D (A D)^T) = U M U^T with U = [W, A D, E D]: with
  // U = Q T, ||R_id||_F = ||T M T^T||_F.
  Matrix U(n, m + 2 * d);
  AdviseHugePages(U.data(), U.size());
  U.leftCols(m) = w_final_;
  SparseTimesDense(A0_, D, U.middleCols(m, d));
  if (E) SparseTimesDense(*E, D, U.rightCols(d));
  else U.rightCols(d) = D;
  // Probes first (U's blocks are overwritten by the QR): for Gaussian Omega (n x s, fixed
  // seed), R(Z Z^T) Omega formed directly from Z, and R_id Omega from W and D.
  constexpr int kProbes = 16;
  std::mt19937_64 rng(0x5eed1d);
  std::normal_distribution<double> gauss;
  Matrix Omega(n, kProbes);
  for (Eigen::Index k = 0; k < Omega.size(); ++k) Omega.data()[k] = gauss(rng);
  const Matrix AtO = A0_.transpose() * Omega;
  const Matrix EtO = E ? Matrix(E->transpose() * Omega) : Omega;
  // R(Z Z^T) Omega = A Z (Z^T E^T Omega) + E Z (Z^T A^T Omega) + B (B^T Omega): n x s products
  // only (forming A Z column by column, as the QR route does, measured no less noisy).
  Matrix direct = B0_ * (B0_.transpose() * Omega);
  Matrix t = Z * (Z.transpose() * EtO), u(n, kProbes);
  SparseTimesDense(A0_, t, u);
  direct += u;
  t.noalias() = Z * (Z.transpose() * AtO);
  if (E) {
    SparseTimesDense(*E, t, u);
    direct += u;
  } else {
    direct += t;
  }
  Matrix ident = w_final_ * (w_final_.transpose() * Omega);
  ident.noalias() -= U.middleCols(m, d) * (D.transpose() * EtO);
  ident.noalias() -= U.rightCols(d) * (D.transpose() * AtO);
  // ||(R - R_id) Omega||_F^2 is at least sigma_1^2 chi^2_s (the rank-one case is the worst),
  // so ||R - R_id||_F <= 5 ||(R - R_id) Omega||_F / sqrt(s) except with probability
  // P(chi^2_16 < 16/25) <= (t e^(1-t))^8 = 1.4e-8 (t = 1/25, the Chernoff bound).
  *discrepancy = 5.0 * (direct - ident).norm() / std::sqrt(static_cast<double>(kProbes));
  Matrix T;
  if (!HouseholderTriangle(&U, &T)) return std::numeric_limits<double>::quiet_NaN();
  const auto Tw = T.leftCols(m), T1 = T.middleCols(m, d), T2 = T.rightCols(d);
  Matrix S = Tw * Tw.transpose();
  const Matrix X = T1 * T2.transpose();
  S -= X + X.transpose();
  return S.norm();
}

void AdiSolver::ReportResidual(const Matrix& Z, double est, double pnorm, double pnorm_out,
                               const Matrix* dropped) {
  const auto t0 = Clock::now();
  const double den_out = Denominator(kind_, na_, ne_, pnorm_out, nq_);
  if (opt_.exact_residual) {
    double r = std::numeric_limits<double>::quiet_NaN();
    if (dropped) {
      // The identity route, kept when the probes confirm it to 5 % (of the residual, or of
      // the tolerance when the residual is far below it).
      double discrepancy = 0.0;
      const double rid = IdentityResidualNorm(Z, *dropped, &discrepancy);
      const double floor = opt_.tolerance * (opt_.contract_residual ? den_out : nq_);
      if (std::isfinite(rid) && discrepancy <= 0.05 * std::max(rid, floor)) {
        r = rid;
        s_.residual_by_identity = true;
      }
    }
    if (!s_.residual_by_identity) r = LowRankResidualNorm(kind_, A0_, B0_, Z, E0_);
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
