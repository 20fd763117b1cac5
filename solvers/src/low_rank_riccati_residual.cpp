/// \file
/// The residual of a low-rank Riccati solution P = Z Z^T without n x n matrices
/// (low_rank_riccati.hpp): with U = [A Z, E Z, B] = Q T (Householder QR) and G = C_r Z,
///   R = U M U^T,  M = [[0, I, 0], [I, -G^T G, 0], [0, 0, I]],  ||R||_F = ||T M T^T||_F,
/// and the norms of its terms from the same T: ||A P E^T||_F = ||T_1 T_2^T||_F,
/// ||E P C_r^T C_r P E^T||_F = ||(T_2 G^T)^T (T_2 G^T)||_F, ||B B^T||_F = ||T_3^T T_3||_F.
/// Also the whitening of C by R and the spectral-norm bound of the compression.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "covprop/core/error.hpp"
#include "covprop/solvers/internal/lr_adi_solver.hpp"  // Num, AdviseHugePages
#include "covprop/solvers/internal/lr_qr.hpp"
#include "covprop/solvers/internal/lr_sparse_product.hpp"
#include "low_rank_riccati_internal.hpp"

namespace covprop {

namespace internal::radi {

LowRankRiccatiResidual ResidualNorms(const SparseMatrix& A, const Matrix& B, const Matrix& Cr,
                                     const Matrix& Z, const SparseMatrix* E) {
  const Eigen::Index n = A.rows(), r = Z.cols(), m = B.cols(), c = 2 * r + m;
  Matrix U(n, c);
  lr::AdviseHugePages(U.data(), U.size());
  lr::SparseTimesDense(A, Z, U.leftCols(r));
  if (E) lr::SparseTimesDense(*E, Z, U.middleCols(r, r));
  else U.middleCols(r, r) = Z;
  U.rightCols(m) = B;
  Matrix T;
  LowRankRiccatiResidual out;
  if (!lr::HouseholderTriangle(&U, &T)) {
    out.residual = std::numeric_limits<double>::quiet_NaN();
    return out;
  }
  const auto T1 = T.leftCols(r), T2 = T.middleCols(r, r), T3 = T.rightCols(m);
  const Matrix H = T2 * (Cr * Z).transpose();  // c x q: E P C_r^T in the basis Q
  const Matrix L = T1 * T2.transpose();
  Matrix S = L + L.transpose();
  S.noalias() -= H * H.transpose();
  S.noalias() += T3 * T3.transpose();
  out.residual = S.norm();
  out.lyapunov_term = L.norm();
  out.gain_term = (H.transpose() * H).norm();
  out.q_term = (T3.transpose() * T3).norm();
  return out;
}

Matrix WhitenedMeasurements(const Matrix& C, const Matrix& R, std::vector<std::string>* warnings) {
  const Eigen::Index q = R.rows();
  Matrix Rs = R;
  const double nrm = R.norm();
  const double asym = nrm > 0 ? (R - R.transpose()).norm() / nrm : 0.0;
  if (asym > 1e-12)
    throw InputError("R must be symmetric (relative asymmetry " + lr::Num(asym) + ")");
  if (asym > 0) {
    Rs = 0.5 * (R + R.transpose());
    warnings->push_back("R is not exactly symmetric (relative asymmetry " + lr::Num(asym) +
                        "): its symmetric part is used");
  }
  if (q > 0) {
    const Eigen::SelfAdjointEigenSolver<Matrix> es(Rs, Eigen::EigenvaluesOnly);
    const double big = es.eigenvalues().cwiseAbs().maxCoeff();
    const double rmin = big > 0 ? es.eigenvalues().minCoeff() / big : 0.0;
    if (!(rmin > 64.0 * static_cast<double>(q) * std::numeric_limits<double>::epsilon()))
      throw InputError("R must be symmetric positive definite (smallest eigenvalue / largest " +
                       lr::Num(rmin) + ")");
  }
  const Eigen::LLT<Matrix> llt(Rs);
  if (llt.info() != Eigen::Success) throw InputError("R must be symmetric positive definite");
  return llt.matrixL().solve(C);
}

double SpectralNormBound(const SparseMatrix& M) {
  Vector rows = Vector::Zero(M.rows()), cols = Vector::Zero(M.cols());
  for (Eigen::Index j = 0; j < M.outerSize(); ++j)
    for (SparseMatrix::InnerIterator it(M, j); it; ++it) {
      rows(it.row()) += std::abs(it.value());
      cols(j) += std::abs(it.value());
    }
  const double one = cols.size() ? cols.maxCoeff() : 0.0;
  const double inf = rows.size() ? rows.maxCoeff() : 0.0;
  return std::min(M.norm(), std::sqrt(one * inf));
}

}  // namespace internal::radi

double LowRankRiccatiResidual::Relative() const {
  const double den = 2.0 * lyapunov_term + gain_term + q_term;
  return den > 0 ? residual / den : residual;
}

LowRankRiccatiResidual LowRankRiccatiResidualNorms(const SparseMatrix& A, const Matrix& B,
                                                   const Matrix& C, const Matrix& R,
                                                   const Matrix& Z, const SparseMatrix* E) {
  const Eigen::Index n = A.rows();
  if (A.cols() != n || B.rows() != n || Z.rows() != n || C.cols() != n ||
      R.rows() != C.rows() || R.cols() != C.rows() ||
      (E && (E->rows() != n || E->cols() != n)))
    throw InputError("LowRankRiccatiResidualNorms: dimension mismatch");
  std::vector<std::string> ignored;
  return internal::radi::ResidualNorms(A, B, internal::radi::WhitenedMeasurements(C, R, &ignored),
                                       Z, E);
}

}  // namespace covprop
