#include "covprop/solvers/internal/psd_components.hpp"

#include <algorithm>
#include <cstddef>
#include <numeric>

#include "covprop/solvers/internal/huge_pages.hpp"

extern "C" {
// LAPACK: Cholesky factorization.
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info,
             std::size_t uplo_len);
}

namespace covprop::internal {

StateSets::StateSets(int n) : parent_(static_cast<std::size_t>(n)) {
  std::iota(parent_.begin(), parent_.end(), 0);
}

int StateSets::Find(int x) {
  while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
  return x;
}

void StateSets::Unite(int a, int b) {
  a = Find(a), b = Find(b);
  if (a != b) parent_[std::max(a, b)] = std::min(a, b);
}

namespace {

// Cholesky factorization (upper triangle, in place) of the k x k matrix at S; true iff it
// succeeds, i.e. S is numerically positive definite.
bool CholeskySucceeds(double* S, int k) {
  int info = 0;
  dpotrf_("U", &k, S, &k, &info, 1);
  return info == 0;
}

}  // namespace

bool ShiftedCholeskyByComponents(const Matrix& Q, StateSets* sets, double delta, Matrix* work,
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

}  // namespace covprop::internal
