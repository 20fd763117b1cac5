#include "covprop/solvers/internal/schur.hpp"

#include <algorithm>
#include <vector>

#include "covprop/solvers/internal/huge_pages.hpp"

extern "C" {
// LAPACK: real Schur factorization A = Z T Z^T.
void dgees_(const char* jobvs, const char* sort, int (*select)(const double*, const double*),
            const int* n, double* a, const int* lda, int* sdim, double* wr, double* wi,
            double* vs, const int* ldvs, double* work, const int* lwork, int* bwork, int* info,
            std::size_t jobvs_len, std::size_t sort_len);
}

namespace covprop::internal {

bool ComputeRealSchur(const Matrix& A, RealSchurForm* schur, std::string* error,
                      bool want_vectors) {
  const Eigen::Index n = A.rows();
  if (A.cols() != n) {
    if (error) *error = "matrix is not square";
    return false;
  }
  if (!A.allFinite()) {
    if (error) *error = "matrix has non-finite entries";
    return false;
  }
  // Both n x n outputs get the huge-page hint before their first touch (internal/huge_pages.hpp).
  ResizeUninitialized(&schur->T, n, n);
  schur->T = A;
  ResizeUninitialized(&schur->U, want_vectors ? n : 0, want_vectors ? n : 0);
  const char* jobvs = want_vectors ? "V" : "N";
  const int ldvs = want_vectors ? static_cast<int>(std::max<Eigen::Index>(n, 1)) : 1;
  double dummy_vs = 0.0;
  double* vs = want_vectors ? schur->U.data() : &dummy_vs;
  schur->eigenvalues.resize(n);
  if (n == 0) return true;
  const int ni = static_cast<int>(n);
  std::vector<double> wr(n), wi(n);
  int sdim = 0, info = 0, lwork = -1;
  double query = 0;
  dgees_(jobvs, "N", nullptr, &ni, schur->T.data(), &ni, &sdim, wr.data(), wi.data(), vs, &ldvs,
         &query, &lwork, nullptr, &info, 1, 1);
  lwork = std::max(static_cast<int>(query), 3 * ni);
  std::vector<double> work(static_cast<std::size_t>(lwork));
  dgees_(jobvs, "N", nullptr, &ni, schur->T.data(), &ni, &sdim, wr.data(), wi.data(), vs, &ldvs,
         work.data(), &lwork, nullptr, &info, 1, 1);
  if (info != 0) {
    if (error)
      *error = info < 0 ? "dgees: invalid argument " + std::to_string(-info)
                        : "the QR algorithm failed to converge (dgees info " +
                              std::to_string(info) + ")";
    return false;
  }
  // dgees leaves rounding-level garbage below the quasi-triangle; make the structure exact.
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = j + 1; i < n; ++i) {
      const bool subdiag_of_2x2 = (i == j + 1) && wi[j] != 0.0 && wi[j] > 0.0;
      if (!subdiag_of_2x2) schur->T(i, j) = 0.0;
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) schur->eigenvalues(i) = {wr[i], wi[i]};
  return true;
}

}  // namespace covprop::internal
