// Dense kernels of the block back-substitution: small products, shifted quasi-triangular
// solves, one block pair in the Schur bases. docs/block-triangular.md ("Kernels").
#include "covprop/solvers/internal/block_triangular_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>

#include "covprop/core/types.hpp"
#include "covprop/solvers/internal/triangular.hpp"
#include "covprop/core/internal/symmetric.hpp"

namespace covprop::internal {

namespace {

// Above this many multiply-adds a block product goes to Eigen (BLAS); below, plain loops
// (no dispatch overhead for the 9 x 1 and 1 x 1 products that dominate sensor models).
constexpr long kSmallProduct = 4096;

// AddProduct below the BLAS threshold, the transpositions fixed at compile time. With A
// transposed every entry of C is a dot product of two contiguous columns.
template <bool TA, bool TB>
void SmallProduct(int m, int n, int k, double alpha, const double* A, int lda, const double* B,
                  int ldb, double* C, int ldc) {
  for (int j = 0; j < n; ++j) {
    double* cj = C + static_cast<std::size_t>(j) * ldc;
    if constexpr (TA) {
      for (int r = 0; r < m; ++r) {
        const double* ar = A + static_cast<std::size_t>(r) * lda;
        double sum = 0;
        for (int t = 0; t < k; ++t)
          sum += ar[t] * (TB ? B[j + static_cast<std::size_t>(t) * ldb]
                             : B[t + static_cast<std::size_t>(j) * ldb]);
        cj[r] += alpha * sum;
      }
    } else {
      for (int t = 0; t < k; ++t) {
        const double b = alpha * (TB ? B[j + static_cast<std::size_t>(t) * ldb]
                                     : B[t + static_cast<std::size_t>(j) * ldb]);
        const double* at = A + static_cast<std::size_t>(t) * lda;
        for (int r = 0; r < m; ++r) cj[r] += at[r] * b;
      }
    }
  }
}

}  // namespace

void AddProduct(int m, int n, int k, double alpha, const double* A, int lda, bool ta,
                const double* B, int ldb, bool tb, double* C, int ldc) {
  if (m == 0 || n == 0 || k == 0) return;
  if (static_cast<long>(m) * n * k > kSmallProduct) {
    using Map = Eigen::Map<const Matrix, 0, Eigen::OuterStride<>>;
    Eigen::Map<Matrix, 0, Eigen::OuterStride<>> Cm(C, m, n, Eigen::OuterStride<>(ldc));
    const Map Am(A, ta ? k : m, ta ? m : k, Eigen::OuterStride<>(lda));
    const Map Bm(B, tb ? n : k, tb ? k : n, Eigen::OuterStride<>(ldb));
    if (!ta && !tb) Cm.noalias() += alpha * Am * Bm;
    else if (!ta) Cm.noalias() += alpha * Am * Bm.transpose();
    else if (!tb) Cm.noalias() += alpha * Am.transpose() * Bm;
    else Cm.noalias() += alpha * Am.transpose() * Bm.transpose();
    return;
  }
  switch ((ta ? 2 : 0) + (tb ? 1 : 0)) {
    case 0: SmallProduct<false, false>(m, n, k, alpha, A, lda, B, ldb, C, ldc); break;
    case 1: SmallProduct<false, true>(m, n, k, alpha, A, lda, B, ldb, C, ldc); break;
    case 2: SmallProduct<true, false>(m, n, k, alpha, A, lda, B, ldb, C, ldc); break;
    default: SmallProduct<true, true>(m, n, k, alpha, A, lda, B, ldb, C, ldc); break;
  }
}

// Back substitution, 2 x 2 bumps by Gaussian elimination with partial pivoting.
void SolveShiftedQuasiTriangular(int m, const double* T, double alpha, double beta, double* y) {
  auto t = [&](int r, int c) { return T[r + static_cast<std::size_t>(c) * m]; };
  int k = m - 1;
  while (k >= 0) {
    if (k > 0 && t(k, k - 1) != 0.0) {
      double a = alpha * t(k - 1, k - 1) + beta, b = alpha * t(k - 1, k);
      double c = alpha * t(k, k - 1), d = alpha * t(k, k) + beta;
      double e = y[k - 1], f = y[k];
      if (std::abs(c) > std::abs(a)) std::swap(a, c), std::swap(b, d), std::swap(e, f);
      const double l = c / a;
      const double y2 = (f - l * e) / (d - l * b);
      const double y1 = (e - b * y2) / a;
      y[k - 1] = y1;
      y[k] = y2;
      const double* c1 = T + static_cast<std::size_t>(k - 1) * m;
      const double* c2 = T + static_cast<std::size_t>(k) * m;
      for (int r = 0; r < k - 1; ++r) y[r] -= alpha * (c1[r] * y1 + c2[r] * y2);
      k -= 2;
    } else {
      const double yk = y[k] / (alpha * t(k, k) + beta);
      y[k] = yk;
      const double* ck = T + static_cast<std::size_t>(k) * m;
      for (int r = 0; r < k; ++r) y[r] -= alpha * ck[r] * yk;
      k -= 1;
    }
  }
}

void SolveBlockPair(bool cont, bool same_block, int mi, const double* Ti, const double* Ui,
                    int mj, const double* Tj, const double* Uj, double* C, double* work) {
  if (mi == 1 && mj == 1) {
    const double ti = Ti[0], tj = Tj[0];
    // fma: 1 - t_i t_j with one rounding (cancellation for |t| near 1 would cost digits).
    C[0] = cont ? -C[0] / (ti + tj) : C[0] / std::fma(-ti, tj, 1.0);
    return;
  }
  const std::size_t mm = static_cast<std::size_t>(mi) * mj;
  double* Y = work;       // Schur-basis right-hand side / solution
  double* Z = work + mm;  // scratch
  if (mj == 1 || mi == 1) {
    // A column (row) of P: one shifted quasi-triangular solve with the larger block.
    const int m = mj == 1 ? mi : mj;
    const double* T = mj == 1 ? Ti : Tj;
    const double* U = mj == 1 ? Ui : Uj;
    const double other = mj == 1 ? Tj[0] : Ti[0];
    std::fill(Y, Y + m, 0.0);
    AddProduct(m, 1, m, -1.0, U, m, true, C, m, false, Y, m);  // Y = -U^T c
    if (cont) SolveShiftedQuasiTriangular(m, T, 1.0, other, Y);
    else SolveShiftedQuasiTriangular(m, T, other, -1.0, Y);
    std::fill(C, C + m, 0.0);
    AddProduct(m, 1, m, 1.0, U, m, false, Y, m, false, C, m);  // c = U y
    return;
  }
  // Y = U_i^T (-C) U_j, triangular solve, C = U_i Y U_j^T.
  std::fill(Z, Z + mm, 0.0);
  AddProduct(mi, mj, mi, -1.0, Ui, mi, true, C, mi, false, Z, mi);
  std::fill(Y, Y + mm, 0.0);
  AddProduct(mi, mj, mj, 1.0, Z, mi, false, Uj, mj, false, Y, mi);
  Eigen::Map<Matrix> Ym(Y, mi, mj);
  const Eigen::Map<const Matrix> Tim(Ti, mi, mi), Tjm(Tj, mj, mj);
  if (same_block) {
    Symmetrize(&Ym);  // rounding of the two transformations
    if (cont) SolveLyapunovTriangular(Tim, Ym, true);
    else SolveSteinTriangular(Tim, Ym, true);
  } else {
    if (cont) SolveSylvesterTriangular(Tim, Tjm, Ym);
    else SolveSteinSylvesterTriangular(Tim, Tjm, Ym);
  }
  std::fill(Z, Z + mm, 0.0);
  AddProduct(mi, mj, mi, 1.0, Ui, mi, false, Y, mi, false, Z, mi);
  std::fill(C, C + mm, 0.0);
  AddProduct(mi, mj, mj, 1.0, Z, mi, false, Uj, mj, true, C, mi);
  if (same_block) {
    Eigen::Map<Matrix> Cm(C, mi, mj);
    Symmetrize(&Cm);
  }
}

}  // namespace covprop::internal
