// The invariant-subspace (Schur) method on the extended pencil, the reference for hard cases:
// it needs neither R^{-1} nor the cross-term transformation, and treats a singular A (discrete)
// through infinite eigenvalues. docs/riccati.md#schur.
//
// In the regulator form of the filter equation (Ar = As^T, B = C^T, L = Ss) the extended pencil
// L - l M of order 2n + p is
//   continuous: L = [Ar 0 B; -Qs -Ar^T -L; L^T B^T R],  M = diag(I, I, 0),
//   discrete:   L = [Ar 0 B; -Qs I -L; L^T 0 R],        M = [I 0 0; 0 Ar^T 0; 0 -B^T 0],
// with [I; P; -K^T] spanning its stable deflating subspace. The last p columns are compressed
// away by a QR factorization of [B; -L; R]; dgges orders the stable eigenvalues of the
// remaining 2n x 2n pencil first and P = Z21 Z11^{-1}.
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "covprop/solvers/internal/riccati.hpp"
#include "covprop/core/internal/symmetric.hpp"

extern "C" {
// LAPACK: ordered generalized real Schur form (QZ) of the pencil (A, B).
void dgges_(const char* jobvsl, const char* jobvsr, const char* sort,
            int (*selctg)(const double*, const double*, const double*), const int* n, double* a,
            const int* lda, double* b, const int* ldb, int* sdim, double* alphar, double* alphai,
            double* beta, double* vsl, const int* ldvsl, double* vsr, const int* ldvsr,
            double* work, const int* lwork, int* bwork, int* info, std::size_t jobvsl_len,
            std::size_t jobvsr_len, std::size_t sort_len);
}

namespace covprop::internal {

using Eigen::Index;

namespace {

// Re(alpha / beta) < 0 (beta may carry the sign; an infinite eigenvalue is never stable).
int SelectContinuous(const double* ar, const double* /*ai*/, const double* b) {
  return (*ar) * (*b) < 0.0 ? 1 : 0;
}

// "1.23e-17" (std::to_string's fixed format prints a tiny rcond as 0.000000).
std::string RcondText(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// |alpha| < |beta|.
int SelectDiscrete(const double* ar, const double* ai, const double* b) {
  return std::hypot(*ar, *ai) < std::abs(*b) ? 1 : 0;
}

}  // namespace

MethodResult SolveSchur(const RiccatiProblem& pr, Matrix* P) {
  MethodResult result;
  const Index n = pr.n, p = pr.p, N = 2 * n + p;
  const Matrix Ar = pr.As.transpose();
  const Matrix B = pr.C->transpose();
  Matrix L = Matrix::Zero(N, N), M = Matrix::Zero(N, N);
  L.block(0, 0, n, n) = Ar;
  L.block(0, 2 * n, n, p) = B;
  L.block(n, 0, n, n) = -pr.Qs;
  L.block(n, 2 * n, n, p) = -pr.Ss;
  L.block(2 * n, 0, p, n) = pr.Ss.transpose();
  L.block(2 * n, 2 * n, p, p) = *pr.R;
  M.block(0, 0, n, n).setIdentity();
  if (pr.continuous) {
    L.block(n, n, n, n) = -Ar.transpose();
    L.block(2 * n, n, p, n) = B.transpose();
    M.block(n, n, n, n).setIdentity();
  } else {
    L.block(n, n, n, n).setIdentity();
    M.block(n, n, n, n) = Ar.transpose();
    M.block(2 * n, n, p, n) = -B.transpose();
  }
  // Compression: the columns of Q2 span the orthogonal complement of range([B; -L; R]).
  Matrix Lr, Mr;
  if (p > 0) {
    const Eigen::HouseholderQR<Matrix> qr(L.rightCols(p));
    const Matrix Qfull = qr.householderQ();
    const Matrix Q2 = Qfull.rightCols(2 * n);
    Lr = Q2.transpose() * L.leftCols(2 * n);
    Mr = Q2.transpose() * M.leftCols(2 * n);
  } else {
    Lr = L;
    Mr = M;
  }
  const int m = static_cast<int>(2 * n);
  std::vector<double> alphar(m), alphai(m), beta(m);
  Matrix Z(2 * n, 2 * n);
  double dummy = 0.0;
  int sdim = 0, info = 0, lwork = -1, ld = std::max(m, 1), one = 1;
  std::vector<int> bwork(m);
  auto select = pr.continuous ? &SelectContinuous : &SelectDiscrete;
  double query = 0.0;
  dgges_("N", "V", "S", select, &m, Lr.data(), &ld, Mr.data(), &ld, &sdim, alphar.data(),
         alphai.data(), beta.data(), &dummy, &one, Z.data(), &ld, &query, &lwork, bwork.data(),
         &info, 1, 1, 1);
  lwork = std::max(static_cast<int>(query), 8 * m + 16);
  std::vector<double> work(lwork);
  dgges_("N", "V", "S", select, &m, Lr.data(), &ld, Mr.data(), &ld, &sdim, alphar.data(),
         alphai.data(), beta.data(), &dummy, &one, Z.data(), &ld, work.data(), &lwork,
         bwork.data(), &info, 1, 1, 1);
  if (info != 0 && info != m + 2) {
    result.status = Status::kNumericalFailure;
    result.message = info < 0 ? "dgges: invalid argument " + std::to_string(-info)
                              : "the QZ algorithm or its reordering failed (dgges info " +
                                    std::to_string(info) + ")";
    return result;
  }
  if (sdim != n) {
    result.status = Status::kNoUniqueSolution;
    result.message = "the extended pencil has " + std::to_string(sdim) + " stable eigenvalues, " +
                     std::to_string(n) + " needed (eigenvalues on the boundary)";
    return result;
  }
  if (info == m + 2)
    result.warnings.push_back(
        "schur: rounding changed eigenvalues near the boundary during the reordering");
  // P = Z21 Z11^{-1}, i.e. Z11^T P^T = Z21^T.
  const Matrix Z11 = Z.topLeftCorner(n, n), Z21 = Z.bottomLeftCorner(n, n);
  const Eigen::PartialPivLU<Matrix> lu(Z11.transpose());
  const double piv = n ? lu.matrixLU().diagonal().cwiseAbs().minCoeff() : 1.0;
  const double rcond = piv == 0.0 ? 0.0 : lu.rcond();
  if (!(rcond > 64.0 * static_cast<double>(n) * std::numeric_limits<double>::epsilon())) {
    result.status = Status::kNoUniqueSolution;
    result.message = "the stable deflating subspace has a singular Z11 (rcond " +
                     RcondText(rcond) + "): no stabilizing solution";
    return result;
  }
  if (rcond < 1e-8)
    result.warnings.push_back("schur: Z11 is ill-conditioned (rcond " + RcondText(rcond) +
                              "); refinement corrects the result");
  *P = lu.solve(Z21.transpose()).transpose();
  Symmetrize(P);
  if (!P->allFinite()) {
    result.status = Status::kNumericalFailure;
    result.message = "schur: the solution has non-finite entries";
  }
  return result;
}

}  // namespace covprop::internal
