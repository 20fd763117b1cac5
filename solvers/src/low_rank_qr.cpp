/// \file
/// The triangular factor of the tall matrices [A Z, E Z, B] of the exact low-rank residuals
/// (internal/lr_qr.hpp).
///
/// LAPACK's dgeqrt (compact WY, recursive level-3 panels, block size 64) rather than dgeqrf
/// (level-2 panels of the block size ilaenv picks): single-threaded, min of 3 on this machine,
/// 1.37 s against 1.82 s for the 79841 x 531 matrix of rail 79841, 0.049 against 0.053 s for
/// 5177 x 413. Both are Householder QR: the same backward error.

#include <algorithm>
#include <vector>

#include "covprop/solvers/internal/lr_qr.hpp"

extern "C" {
void dgeqrt_(const int* m, const int* n, const int* nb, double* a, const int* lda, double* t,
             const int* ldt, double* work, int* info);
}

namespace covprop::internal::lr {

bool HouseholderTriangle(Matrix* U, Matrix* T) {
  const Eigen::Index n = U->rows(), c = U->cols();
  *T = Matrix::Zero(c, c);
  if (c == 0 || n == 0) return true;
  const int mi = static_cast<int>(n), ci = static_cast<int>(c), lda = mi;
  const int nb = std::max(1, std::min<int>(64, std::min(mi, ci)));
  std::vector<double> t(static_cast<std::size_t>(nb) * static_cast<std::size_t>(ci));
  std::vector<double> work(static_cast<std::size_t>(nb) * static_cast<std::size_t>(ci));
  int info = 0;
  dgeqrt_(&mi, &ci, &nb, U->data(), &lda, t.data(), &nb, work.data(), &info);
  if (info != 0) return false;
  const Eigen::Index rows = std::min(n, c);
  T->topRows(rows) = U->topRows(rows).triangularView<Eigen::Upper>();
  return true;
}

}  // namespace covprop::internal::lr
