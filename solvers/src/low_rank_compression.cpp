/// \file
/// Compression of the low-rank ADI factor (docs/low-rank-adi.md): from the eigen-decomposition
/// Z^T Z = V diag(l) V^T, X = Z Z^T = (Z V) (Z V)^T, and the smallest directions are dropped
/// while the residual bound allows.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include <Eigen/Eigenvalues>

#include "covprop/solvers/internal/lr_adi_solver.hpp"

extern "C" {
void dsyevd_(const char* jobz, const char* uplo, const int* n, double* a, const int* lda,
             double* w, double* work, const int* lwork, int* iwork, const int* liwork, int* info,
             std::size_t jobz_len, std::size_t uplo_len);
}

namespace covprop::internal::lr {

namespace {

/// Eigen-decomposition of a symmetric matrix, eigenvalues ascending: LAPACK's divide and conquer
/// (dsyevd, level 3: 15 ms against Eigen's 45-50 ms for the 413 x 413 Gram matrix of rail
/// 20209), Eigen's solver if LAPACK fails. False if both fail.
bool SymmetricEigen(const Matrix& G, Vector* l, Matrix* V) {
  const int k = static_cast<int>(G.rows());
  *V = G;
  l->resize(k);
  if (k == 0) return true;
  int lwork = -1, liwork = -1, info = 0, iquery = 0;
  double query = 0.0;
  dsyevd_("V", "L", &k, V->data(), &k, l->data(), &query, &lwork, &iquery, &liwork, &info, 1, 1);
  if (info == 0) {
    lwork = std::max(1, static_cast<int>(query));
    liwork = std::max(1, iquery);
    std::vector<double> work(static_cast<size_t>(lwork));
    std::vector<int> iwork(static_cast<size_t>(liwork));
    dsyevd_("V", "L", &k, V->data(), &k, l->data(), work.data(), &lwork, iwork.data(), &liwork,
            &info, 1, 1);
    if (info == 0 && l->allFinite()) return true;
  }
  Eigen::SelfAdjointEigenSolver<Matrix> es(G);
  if (es.info() != Eigen::Success) return false;
  *l = es.eigenvalues();
  *V = es.eigenvectors();
  return true;
}

/// Upper bound on ||M||_2 without an eigenvalue computation: min(||M||_F, sqrt(||M||_1 ||M||_inf)).
double TwoNormBound(const SparseMatrix& M) {
  Vector col = Vector::Zero(M.cols()), row = Vector::Zero(M.rows());
  for (Eigen::Index j = 0; j < M.outerSize(); ++j)
    for (SparseMatrix::InnerIterator it(M, j); it; ++it) {
      col(it.col()) += std::abs(it.value());
      row(it.row()) += std::abs(it.value());
    }
  const double n1 = col.size() ? col.maxCoeff() : 0.0, ninf = row.size() ? row.maxCoeff() : 0.0;
  return std::min(M.norm(), std::sqrt(n1 * ninf));
}

}  // namespace

Eigen::Index AdiSolver::DirectionsToDrop(const Vector& l, double est, double pnorm) const {
  const Eigen::Index k = l.size();
  // Allowed ||Delta X||_F so that the residual measure moves by at most fraction * tol:
  // ||Delta R||_F <= 2 ||A||_2 ||E||_2 ||Delta X||_F (continuous) and
  // (||A||_2^2 + ||E||_2^2) ||Delta X||_F (discrete), with the rigorous bound
  // ||M||_2 <= min(||M||_F, sqrt(||M||_1 ||M||_inf)) (the second is far tighter than the
  // Frobenius norm for FEM matrices: rail 20209 keeps fewer columns for the same guarantee).
  const double a2 = TwoNormBound(A0_), e2 = E0_ ? TwoNormBound(*E0_) : 1.0;
  const double op = kind_ == EquationKind::kContinuous ? 2.0 * a2 * e2 : a2 * a2 + e2 * e2;
  const double den = opt_.contract_residual ? Denominator(kind_, na_, ne_, pnorm, nq_) : nq_;
  // Budget in the stopping measure: compression_fraction * tol, or half of the room the
  // ADI residual left below tol if that is more (the uncompressed residual is `est`, so
  // the compressed one stays <= est + budget < tol; the exact check confirms it).
  const double budget =
      std::max(opt_.compression_fraction * opt_.tolerance, 0.5 * (opt_.tolerance - est));
  const double allowed = op > 0 ? budget * den / op : 0.0;
  // Smallest first, while the dropped part stays within the allowance. Directions at the
  // rounding level of Z^T Z are dropped by the same rule (kept when the allowance is
  // tighter than that level: keeping all of V reproduces Z Z^T exactly).
  double dropped2 = 0.0;
  Eigen::Index drop = 0;
  while (drop < k) {
    const double li = std::max(l(drop), 0.0);
    if (dropped2 + li * li > allowed * allowed) break;
    dropped2 += li * li;
    ++drop;
  }
  return drop;
}

bool AdiSolver::IdentityRoute(Eigen::Index c, Eigen::Index keep) const {
  if (!opt_.exact_residual || !opt_.residual_identity || kind_ != EquationKind::kContinuous ||
      !real_steps_only_ ||
      w_final_.cols() != B0_.cols())
    return false;
  // Flops (over 2 n): the Gram matrix of [W, A Z_d, E Z_d] plus Z V_d, against the QR of
  // [A Z, E Z, B]. Left out: the sparse products and the 16 probes (8 n 16 c flops, a tenth of
  // the QR at rail scale).
  const double m = static_cast<double>(B0_.cols()), d = static_cast<double>(c - keep),
               r = static_cast<double>(keep), cc = static_cast<double>(c);
  return 0.5 * (m + 2 * d) * (m + 2 * d) + cc * d < (2 * r + m) * (2 * r + m);
}

void AdiSolver::Compress(double est, ChunkedFactor* Zp, Gram* gramp, Matrix* Zout,
                         double* pnorm_adi, double* pnorm_result, Matrix* dropped,
                         bool* identity) {
  ChunkedFactor& Z = *Zp;
  Gram& gram = *gramp;
  const auto t0 = Clock::now();
  gram.Update(Z);
  const double pnorm = gram.FrobeniusNorm();
  double pnorm_out = pnorm;  // ||Z^T Z||_F of what is returned
  *identity = false;
  if (opt_.compress && Z.cols > 0) {
    Vector l;
    Matrix V;
    if (SymmetricEigen(gram.G, &l, &V)) {
      // l ascending, V orthonormal eigenvectors
      const Eigen::Index drop = DirectionsToDrop(l, est, pnorm), keep = l.size() - drop;
      Matrix Vr = V.rightCols(keep).rowwise().reverse();
      Z.Times(Vr, Zout);
      // ||X||_F of the result without another n r^2 product: Zout^T Zout = diag(kept l).
      pnorm_out = l.tail(keep).cwiseMax(0.0).norm();
      *identity = IdentityRoute(Z.cols, keep);
      if (*identity) Z.Times(V.leftCols(drop), dropped);
    } else {
      s_.warnings.push_back("compression skipped: eigen-decomposition of Z^T Z failed");
      *Zout = Z.Assemble();
    }
  } else {
    *Zout = Z.Assemble();
  }
  if (Zout->cols() == Z.cols && !*identity && IdentityRoute(Z.cols, Z.cols)) {
    *identity = true;  // nothing dropped: R(Z Z^T) = W W^T
    dropped->resize(Z.n, 0);
  }
  Z.Release();
  gram.G.resize(0, 0);
  s_.seconds_compression = Since(t0);
  s_.rank = static_cast<int>(Zout->cols());
  *pnorm_adi = pnorm;
  *pnorm_result = pnorm_out;
}

}  // namespace covprop::internal::lr
