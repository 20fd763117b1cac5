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

double AdiSolver::IdentityResidualNorm(const Matrix& Z, const Matrix& D, double gram_floor,
                                       double* discrepancy) const {
  const Eigen::Index n = Z.rows(), m = w_final_.cols(), d = D.cols();
  const SparseMatrix* E = E0_;
  // R_id = W W^T - (A D (E D)^T + E D (A D)^T) = U M U^T with U = [W, A D, E D].
  Matrix U(n, m + 2 * d);
  AdviseHugePages(U.data(), U.size());
  U.leftCols(m) = w_final_;
  SparseTimesDense(A0_, D, U.middleCols(m, d));
  if (E) SparseTimesDense(*E, D, U.rightCols(d));
  else U.rightCols(d) = D;
  // Probes first (U's blocks are rescaled and may be overwritten by a QR below): for Gaussian
  // Omega (n x s, fixed seed), R(Z Z^T) Omega formed directly from Z, and R_id Omega from W
  // and D.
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
  // ||R_id||_F^2 = tr((G M)^2) from the Gram matrix G = U^T U (M = diag(I, -J), J swapping the
  // A D and E D blocks), half the flops of a QR. Unlike the QR route's terms A Z (E Z)^T, of
  // the size of ||A X E||, these are of the residual's own size (W W^T is the ADI residual,
  // D D^T what compression dropped), so there is little cancellation: with A D and E D scaled
  // to equal norms (R_id depends on their products only), the rounding of G moves
  // ||R_id||_F^2 by at most about 2 n eps T^2, T = ||W||_F^2 + 2 ||A D||_F ||E D||_F. The
  // value is kept when that moves ||R_id|| by at most 1e-3 of max(||R_id||, floor); else the
  // QR of U.
  const double na = U.middleCols(m, d).norm(), ne = U.rightCols(d).norm();
  if (na > 0.0 && ne > 0.0) {
    const double scale = std::sqrt(na / ne);
    U.middleCols(m, d) /= scale;
    U.rightCols(d) *= scale;
  }
  const double terms = w_final_.squaredNorm() + 2.0 * na * ne;
  const Eigen::Index k = m + 2 * d;
  Matrix G(k, k);
  if (k > 0) {
    const int ni = static_cast<int>(n), ki = static_cast<int>(k);
    const double one = 1.0, zero = 0.0;
    dsyrk_("L", "T", &ki, &ni, &one, U.data(), &ni, &zero, G.data(), &ki);  // Eigen's blas.h
    G.triangularView<Eigen::StrictlyUpper>() = G.transpose();
  }
  Matrix K(k, k);
  K.leftCols(m) = G.leftCols(m);
  K.middleCols(m, d) = -G.rightCols(d);
  K.rightCols(d) = -G.middleCols(m, d);
  const double rid2 = (K.array() * K.transpose().array()).sum();
  const double rid = std::sqrt(std::max(rid2, 0.0));
  const double wobble =
      std::sqrt(2.0 * static_cast<double>(n) * std::numeric_limits<double>::epsilon()) * terms;
  if (std::isfinite(rid) && wobble <= 1e-3 * std::max(rid, gram_floor)) return rid;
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
      const double floor = opt_.tolerance * (opt_.contract_residual ? den_out : nq_);
      const double rid = IdentityResidualNorm(Z, *dropped, floor, &discrepancy);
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
