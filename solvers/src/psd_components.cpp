// PSD test by connected components (covprop/solvers/internal/psd_components.hpp) and its public
// form IsPositiveSemidefiniteByComponents (covprop/solvers/block_triangular.hpp).
#include "covprop/solvers/internal/psd_components.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/core/internal/validation.hpp"
#include "covprop/solvers/block_triangular.hpp"
#include "covprop/solvers/internal/huge_pages.hpp"

extern "C" {
// LAPACK: Cholesky factorization.
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info,
             std::size_t uplo_len);
}

namespace covprop {

namespace internal {

namespace {

// Cholesky factorization (upper triangle, in place) of the k x k matrix at S; true iff it
// succeeds, i.e. S is numerically positive definite.
bool CholeskySucceeds(double* S, int k) {
  int info = 0;
  dpotrf_("U", &k, S, &k, &info, 1);
  return info == 0;
}

}  // namespace

bool ShiftedCholeskyByComponents(const Eigen::Ref<const Matrix>& Q, DisjointSets* sets, double delta, Matrix* work,
                                 bool* work_is_factor) {
  const int n = static_cast<int>(Q.rows());
  if (work_is_factor) *work_is_factor = false;
  if (n == 0) return true;
  // Members grouped by root (counting sort, ascending within a set).
  std::vector<int> count(n + 1, 0), root(n);
  for (int i = 0; i < n; ++i) ++count[(root[i] = sets->Find(i)) + 1];
  if (count[1] == n) {  // one set: Q itself
    ResizeUninitialized(work, n, n);
    *work = Q;
    work->diagonal().array() += delta;
    const bool ok = CholeskySucceeds(work->data(), n);
    if (work_is_factor) *work_is_factor = ok;
    return ok;
  }
  for (int i = 0; i < n; ++i) count[i + 1] += count[i];
  std::vector<int> members(n), fill(count.begin(), count.end() - 1);
  for (int i = 0; i < n; ++i) members[fill[root[i]]++] = i;
  for (int g = 0; g < n; ++g) {
    const int k = count[g + 1] - count[g];
    if (k == 0) continue;
    const int* m = members.data() + count[g];
    if (k == 1) {
      if (!(Q(m[0], m[0]) + delta > 0.0)) return false;
      continue;
    }
    if (work->size() < static_cast<Eigen::Index>(k) * k) work->resize(k, k);
    double* S = work->data();  // k x k, leading dimension k
    for (int c = 0; c < k; ++c)
      for (int r = 0; r <= c; ++r) S[static_cast<std::size_t>(c) * k + r] = Q(m[r], m[c]);
    for (int c = 0; c < k; ++c) S[static_cast<std::size_t>(c) * k + c] += delta;
    if (!CholeskySucceeds(S, k)) return false;
  }
  return true;
}

bool PsdByComponents(const Eigen::Ref<const Matrix>& Q, double delta, Matrix* work, bool* work_is_factor,
                     const SparsityPattern* nonzeros) {
  const int n = static_cast<int>(Q.rows());
  if (work_is_factor) *work_is_factor = false;
  if (n == 0) return true;
  if (delta < 0) {
    double norm1 = 0;
    for (int c = 0; c < n; ++c) {
      double s = 0;
      if (nonzeros) {
        for (int q = nonzeros->col_start[c]; q < nonzeros->col_start[c + 1]; ++q)
          s += std::abs(Q(nonzeros->row[q], c));
      } else {
        for (int r = 0; r < n; ++r) s += std::abs(Q(r, c));
      }
      norm1 = std::max(norm1, s);
    }
    delta = 64.0 * n * std::numeric_limits<double>::epsilon() * norm1;
  }
  DisjointSets sets(n);
  if (nonzeros) {
    for (int c = 0; c < n; ++c)
      for (int q = nonzeros->col_start[c]; q < nonzeros->col_start[c + 1]; ++q)
        if (nonzeros->row[q] < c) sets.Unite(nonzeros->row[q], c);
  } else {
    int prefix = 1;  // states 0 .. prefix-1 are known to be one component
    for (int c = 1; c < n; ++c) {
      const double* col = Q.data() + static_cast<Eigen::Index>(c) * Q.outerStride();
      for (int r = 0; r < c; ++r) {
        if (col[r] == 0.0) continue;
        sets.Unite(r, c);
        if (prefix == c) {  // every r' < c is in r's component already
          prefix = c + 1;
          break;
        }
      }
    }
  }
  return ShiftedCholeskyByComponents(Q, &sets, delta, work, work_is_factor);
}

}  // namespace internal

bool IsPositiveSemidefiniteByComponents(const Matrix& Q, double delta) {
  if (Q.rows() != Q.cols())
    throw InputError("Q must be square (it is " + SizeText(Q) + ")");
  const internal::SparsityPattern nonzeros = internal::NonzeroPattern(Q);  // one pass
  Matrix work;
  return internal::PsdByComponents(Q, delta, &work, nullptr, &nonzeros);
}

}  // namespace covprop
