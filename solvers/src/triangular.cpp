// Quasi-triangular kernels of Bartels-Stewart, solved by recursive blocking (RECSY style):
// each level splits the larger dimension (never inside a 2x2 Schur block), solves one half,
// updates the other with a matrix product and recurses. Below kBaseSize a column-oriented
// substitution with 1x1/2x2 blocks finishes the job. The recurrences are in docs/solvers.md.
#include "covprop/solvers/internal/triangular.hpp"

#include <cmath>
#include <limits>

#include "covprop/solvers/internal/schur.hpp"

// dsyr2k_ is declared by Eigen's BLAS binding (Eigen/src/misc/blas.h), which the library's
// EIGEN_USE_BLAS pulls in.
#ifndef EIGEN_USE_BLAS
#error "covprop's solvers are built with EIGEN_USE_BLAS"
#endif

namespace covprop::internal {
namespace {

constexpr Eigen::Index kBaseSize = 32;

using Eigen::Index;

// Upper triangle of C += alpha (A B^T + B A^T); A and B are n x k with unit inner stride.
void Syr2kUpper(double alpha, const Matrix& A, const Matrix& B, MatrixRef C) {
  const int n = static_cast<int>(C.rows()), k = static_cast<int>(A.cols());
  if (n == 0 || k == 0) return;
  const int lda = static_cast<int>(A.outerStride()), ldb = static_cast<int>(B.outerStride());
  const int ldc = static_cast<int>(C.outerStride());
  const double beta = 1.0;
  dsyr2k_("U", "N", &n, &k, &alpha, A.data(), &lda, B.data(), &ldb, &beta, C.data(), &ldc);
}

// Y = T X with T quasi-upper-triangular: a triangular product (dtrmm, half the flops of a
// general one) plus the O(n^2) contribution of the 2x2 blocks' subdiagonal entries.
Matrix QuasiTriangularTimes(const ConstMatrixRef& T, const ConstMatrixRef& X) {
  Matrix Y(T.rows(), X.cols());
  Y.noalias() = T.triangularView<Eigen::Upper>() * X;
  for (Index i = 0; i + 1 < T.rows(); ++i)
    if (T(i + 1, i) != 0.0) Y.row(i + 1) += T(i + 1, i) * X.row(i);
  return Y;
}

// Y = X T^T with T quasi-upper-triangular, as above.
Matrix TimesQuasiTriangularTransposed(const ConstMatrixRef& X, const ConstMatrixRef& T) {
  Matrix Y(X.rows(), T.rows());
  Y.noalias() = X * T.transpose().triangularView<Eigen::Lower>();
  for (Index i = 0; i + 1 < T.rows(); ++i)
    if (T(i + 1, i) != 0.0) Y.col(i + 1) += T(i + 1, i) * X.col(i);
  return Y;
}

// Copies the strict upper triangle onto the strict lower one (explicit loop: no aliasing doubt).
void MirrorUpper(MatrixRef C) {
  const Index n = C.rows();
  for (Index j = 0; j < n; ++j)
    for (Index i = j + 1; i < n; ++i) C(i, j) = C(j, i);
}

// A split point near the middle that does not cut a 2x2 block of T.
Index SplitPoint(const ConstMatrixRef& T) {
  const Index n = T.rows();
  Index mid = n / 2;
  if (mid > 0 && mid < n && T(mid, mid - 1) != 0.0) ++mid;
  return mid;
}

// Start of the diagonal block that ends at row `end` (exclusive).
inline Index BlockStartEndingAt(const ConstMatrixRef& T, Index end) {
  if (end >= 2 && T(end - 1, end - 2) != 0.0) return end - 2;
  return end - 1;
}

// Solves the k x k system K x = r (k <= 4) by Gaussian elimination with complete pivoting.
// Tiny pivots are replaced by smin, as LAPACK's dlasy2 does, so a (near) singular block gives a
// large but finite answer instead of Inf/NaN; uniqueness is checked before any solve. k is a
// template argument: the loops unroll (this runs once per 1x1/2x2 block pair, n^2 / 4 times).
template <int k>
inline void SolveSmall(double (&K)[4][4], double (&r)[4], double (&x)[4]) {
  int col_perm[4] = {0, 1, 2, 3};
  double scale = 0.0;
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k; ++j) scale = std::max(scale, std::abs(K[i][j]));
  const double smin =
      std::max(std::numeric_limits<double>::epsilon() * scale, std::numeric_limits<double>::min());
  for (int p = 0; p < k; ++p) {
    int pi = p, pj = p;
    double best = -1.0;
    for (int i = p; i < k; ++i)
      for (int j = p; j < k; ++j)
        if (std::abs(K[i][j]) > best) best = std::abs(K[i][j]), pi = i, pj = j;
    if (pi != p) {
      for (int j = 0; j < k; ++j) std::swap(K[p][j], K[pi][j]);
      std::swap(r[p], r[pi]);
    }
    if (pj != p) {
      for (int i = 0; i < k; ++i) std::swap(K[i][p], K[i][pj]);
      std::swap(col_perm[p], col_perm[pj]);
    }
    if (std::abs(K[p][p]) < smin) K[p][p] = smin;
    for (int i = p + 1; i < k; ++i) {
      const double f = K[i][p] / K[p][p];
      for (int j = p + 1; j < k; ++j) K[i][j] -= f * K[p][j];
      r[i] -= f * r[p];
    }
  }
  double y[4];
  for (int i = k - 1; i >= 0; --i) {
    double s = r[i];
    for (int j = i + 1; j < k; ++j) s -= K[i][j] * y[j];
    y[i] = s / K[i][i];
  }
  for (int i = 0; i < k; ++i) x[col_perm[i]] = y[i];
}

// Tiny block equation on a p x q block (p, q in {1, 2}, template arguments):
//   stein == false:  a X + X b^T = R     stein == true:  a X b^T - X = R
// a is p x p (leading dimension la), b is q x q (lb), R p x q (lr), overwritten by X.
template <int p, int q>
inline void SolveTinyBlock(const double* a, Index la, const double* b, Index lb, double* R,
                           Index lr, bool stein) {
  constexpr int k = p * q;
  double K[4][4] = {};
  double r[4] = {}, x[4] = {};
  // vec(X) is column-major: index (i, j) -> i + p j.
  for (int j = 0; j < q; ++j)
    for (int i = 0; i < p; ++i) {
      const int row = i + p * j;
      r[row] = R[i + j * lr];
      for (int l = 0; l < q; ++l)
        for (int m = 0; m < p; ++m) {
          const int col = m + p * l;
          const double aim = a[i + m * la], bjl = b[j + l * lb];
          K[row][col] = stein ? aim * bjl - (row == col ? 1.0 : 0.0)
                              : (j == l ? aim : 0.0) + (i == m ? bjl : 0.0);
        }
    }
  SolveSmall<k>(K, r, x);
  for (int j = 0; j < q; ++j)
    for (int i = 0; i < p; ++i) R[i + j * lr] = x[i + p * j];
}

inline void SolveTinyBlock(Index p, Index q, const double* a, Index la, const double* b,
                           Index lb, double* R, Index lr, bool stein) {
  if (p == 1) {
    if (q == 1) SolveTinyBlock<1, 1>(a, la, b, lb, R, lr, stein);
    else SolveTinyBlock<1, 2>(a, la, b, lb, R, lr, stein);
  } else {
    if (q == 1) SolveTinyBlock<2, 1>(a, la, b, lb, R, lr, stein);
    else SolveTinyBlock<2, 2>(a, la, b, lb, R, lr, stein);
  }
}

// dst[0..len) -= x0 * s0[..] (+ x1 * s1[..]): the column updates of the base cases, on
// contiguous columns (what lets the compiler vectorize them).
inline void SubtractColumns(double* __restrict dst, Index len, const double* __restrict s0,
                            double x0, const double* __restrict s1, double x1, bool two) {
  if (two) {
    for (Index t = 0; t < len; ++t) dst[t] -= x0 * s0[t] + x1 * s1[t];
  } else {
    for (Index t = 0; t < len; ++t) dst[t] -= x0 * s0[t];
  }
}

// ---- Base cases: column-block substitution -------------------------------------------------
// Column-oriented: once a p x q block X(I, J) is solved, its contribution is subtracted from
// the rows above it (columns of T1, contiguous) and, once a column block is done, from the
// columns left of it (columns of X, contiguous). The same flops as the row-oriented dot
// products, on unit-stride data.

// T1 X + X T2^T = C.
void SylvesterBase(const ConstMatrixRef& T1, const ConstMatrixRef& T2, MatrixRef C) {
  const Index m = T1.rows(), n = T2.rows();
  const double* t1 = T1.data();
  const double* t2 = T2.data();
  double* c = C.data();
  const Index l1 = T1.outerStride(), l2 = T2.outerStride(), lc = C.outerStride();
  Index jend = n;
  while (jend > 0) {
    const Index j = BlockStartEndingAt(T2, jend);
    const Index q = jend - j;
    // T1 X_J + X_J b^T = C_J; the columns right of J are already subtracted.
    Index iend = m;
    while (iend > 0) {
      const Index i = BlockStartEndingAt(T1, iend);
      const Index p = iend - i;
      SolveTinyBlock(p, q, t1 + i + i * l1, l1, t2 + j + j * l2, l2, c + i + j * lc, lc, false);
      // C(0:i, J) -= T1(0:i, I) X(I, J)
      for (Index cc = 0; cc < q; ++cc) {
        double* col = c + (j + cc) * lc;
        const double* s0 = t1 + i * l1;
        SubtractColumns(col, i, s0, col[i], p == 2 ? s0 + l1 : s0, p == 2 ? col[i + 1] : 0.0,
                        p == 2);
      }
      iend = i;
    }
    // C(:, 0:j) -= X_J T2(0:j, J)^T
    for (Index cc = 0; cc < j; ++cc)
      SubtractColumns(c + cc * lc, m, c + j * lc, t2[cc + j * l2], c + (j + q - 1) * lc,
                      q == 2 ? t2[cc + (j + 1) * l2] : 0.0, q == 2);
    jend = j;
  }
}

// T1 X T2^T - X = C. With G = T1 X: for block (I, J) the right-hand side is
// C(I, J) - [T1(I, below I) X(below I, J)] b^T - [T1 X(:, right of J) T2(J, right of J)^T](I, :),
// the first bracket accumulated in Gj (m x q) as blocks below are solved, the second in W
// (m x n, W(:, c) = sum over solved columns r of T2(c, r) X(:, r)) and applied as T1 W_J.
void SteinSylvesterBase(const ConstMatrixRef& T1, const ConstMatrixRef& T2, MatrixRef C) {
  const Index m = T1.rows(), n = T2.rows();
  const double* t1 = T1.data();
  const double* t2 = T2.data();
  double* c = C.data();
  const Index l1 = T1.outerStride(), l2 = T2.outerStride(), lc = C.outerStride();
  // Base sizes are at most kBaseSize: fixed buffers on the stack.
  double W[kBaseSize * kBaseSize] = {};
  double G[kBaseSize * 2];
  Index jend = n;
  while (jend > 0) {
    const Index j = BlockStartEndingAt(T2, jend);
    const Index q = jend - j;
    const double* b = t2 + j + j * l2;
    // C_J -= T1 W_J (T1 quasi-upper-triangular: column k has rows 0 .. k+1).
    if (jend < n) {
      for (Index cc = 0; cc < q; ++cc) {
        double* col = c + (j + cc) * lc;
        const double* w = W + (j + cc) * m;
        for (Index k = 0; k < m; ++k)
          if (w[k] != 0.0)
            SubtractColumns(col, std::min(k + 2, m), t1 + k * l1, w[k], t1 + k * l1, 0.0, false);
      }
    }
    std::fill(G, G + 2 * m, 0.0);
    Index iend = m;
    while (iend > 0) {
      const Index i = BlockStartEndingAt(T1, iend);
      const Index p = iend - i;
      double* cij = c + i + j * lc;
      // C(I, J) -= G(I, :) b^T
      for (Index r = 0; r < p; ++r)
        for (Index cc = 0; cc < q; ++cc) {
          double s = 0.0;
          for (Index l = 0; l < q; ++l) s += G[(i + r) + l * m] * b[cc + l * l2];
          cij[r + cc * lc] -= s;
        }
      SolveTinyBlock(p, q, t1 + i + i * l1, l1, b, l2, cij, lc, true);
      // G(0:i, :) += T1(0:i, I) X(I, J)  (as a subtraction of the negated block)
      for (Index cc = 0; cc < q; ++cc)
        SubtractColumns(G + cc * m, i, t1 + i * l1, -cij[cc * lc], t1 + (i + p - 1) * l1,
                        p == 2 ? -cij[1 + cc * lc] : 0.0, p == 2);
      iend = i;
    }
    // W(:, 0:j) += X_J T2(0:j, J)^T
    for (Index cc = 0; cc < j; ++cc)
      SubtractColumns(W + cc * m, m, c + j * lc, -t2[cc + j * l2], c + (j + q - 1) * lc,
                      q == 2 ? -t2[cc + (j + 1) * l2] : 0.0, q == 2);
    jend = j;
  }
}

// ---- Recursive drivers ---------------------------------------------------------------------

void SylvesterRec(const ConstMatrixRef& T1, const ConstMatrixRef& T2, MatrixRef C) {
  const Index m = T1.rows(), n = T2.rows();
  if (m == 0 || n == 0) return;
  if (std::max(m, n) <= kBaseSize) return SylvesterBase(T1, T2, C);
  if (m >= n) {
    const Index h = SplitPoint(T1);
    const Index m2 = m - h;
    // A22 X2 + X2 T2^T = C2 ; A11 X1 + X1 T2^T = C1 - A12 X2
    SylvesterRec(T1.bottomRightCorner(m2, m2), T2, C.bottomRows(m2));
    C.topRows(h).noalias() -= T1.topRightCorner(h, m2) * C.bottomRows(m2);
    SylvesterRec(T1.topLeftCorner(h, h), T2, C.topRows(h));
  } else {
    const Index h = SplitPoint(T2);
    const Index n2 = n - h;
    // T1 Xb + Xb B22^T = Cb ; T1 Xa + Xa B11^T = Ca - Xb B12^T
    SylvesterRec(T1, T2.bottomRightCorner(n2, n2), C.rightCols(n2));
    C.leftCols(h).noalias() -= C.rightCols(n2) * T2.topRightCorner(h, n2).transpose();
    SylvesterRec(T1, T2.topLeftCorner(h, h), C.leftCols(h));
  }
}

void SteinSylvesterRec(const ConstMatrixRef& T1, const ConstMatrixRef& T2, MatrixRef C) {
  const Index m = T1.rows(), n = T2.rows();
  if (m == 0 || n == 0) return;
  if (std::max(m, n) <= kBaseSize) return SteinSylvesterBase(T1, T2, C);
  if (m >= n) {
    const Index h = SplitPoint(T1);
    const Index m2 = m - h;
    // A22 X2 T2^T - X2 = C2 ; A11 X1 T2^T - X1 = C1 - A12 (X2 T2^T)
    SteinSylvesterRec(T1.bottomRightCorner(m2, m2), T2, C.bottomRows(m2));
    const Matrix Y = TimesQuasiTriangularTransposed(C.bottomRows(m2), T2);
    C.topRows(h).noalias() -= T1.topRightCorner(h, m2) * Y;
    SteinSylvesterRec(T1.topLeftCorner(h, h), T2, C.topRows(h));
  } else {
    const Index h = SplitPoint(T2);
    const Index n2 = n - h;
    // T1 Xb B22^T - Xb = Cb ; T1 Xa B11^T - Xa = Ca - (T1 Xb) B12^T
    SteinSylvesterRec(T1, T2.bottomRightCorner(n2, n2), C.rightCols(n2));
    const Matrix Y = QuasiTriangularTimes(T1, C.rightCols(n2));
    C.leftCols(h).noalias() -= Y * T2.topRightCorner(h, n2).transpose();
    SteinSylvesterRec(T1, T2.topLeftCorner(h, h), C.leftCols(h));
  }
}

// Symmetric Lyapunov T X + X T^T = C; only the upper triangle of C is read and written at each
// level (the full block is mirrored before the base case).
void LyapunovSymRec(const ConstMatrixRef& T, MatrixRef C) {
  const Index n = T.rows();
  if (n == 0) return;
  if (n <= kBaseSize) {
    MirrorUpper(C);
    SylvesterBase(T, T, C);
    return;
  }
  const Index h = SplitPoint(T);
  const Index n2 = n - h;
  auto T11 = T.topLeftCorner(h, h);
  auto T12 = T.topRightCorner(h, n2);
  auto T22 = T.bottomRightCorner(n2, n2);
  // X22 ; X12 from T11 X12 + X12 T22^T = C12 - T12 X22 ;
  // X11 from T11 X11 + X11 T11^T = C11 - (T12 X12^T + X12 T12^T).
  LyapunovSymRec(T22, C.bottomRightCorner(n2, n2));
  MirrorUpper(C.bottomRightCorner(n2, n2));
  C.topRightCorner(h, n2).noalias() -= T12 * C.bottomRightCorner(n2, n2);
  SylvesterRec(T11, T22, C.topRightCorner(h, n2));
  Syr2kUpper(-1.0, Matrix(T12), Matrix(C.topRightCorner(h, n2)), C.topLeftCorner(h, h));
  LyapunovSymRec(T11, C.topLeftCorner(h, h));
}

// Symmetric Stein T X T^T - X = C (upper triangle, as above).
void SteinSymRec(const ConstMatrixRef& T, MatrixRef C) {
  const Index n = T.rows();
  if (n == 0) return;
  if (n <= kBaseSize) {
    MirrorUpper(C);
    SteinSylvesterBase(T, T, C);
    return;
  }
  const Index h = SplitPoint(T);
  const Index n2 = n - h;
  auto T11 = T.topLeftCorner(h, h);
  auto T12 = T.topRightCorner(h, n2);
  auto T22 = T.bottomRightCorner(n2, n2);
  // X22 ; X12: T11 X12 T22^T - X12 = C12 - (T12 X22) T22^T ;
  // X11: T11 X11 T11^T - X11 = C11 - (W T12^T + T12 W^T), W = T11 X12 + T12 X22 / 2.
  SteinSymRec(T22, C.bottomRightCorner(n2, n2));
  MirrorUpper(C.bottomRightCorner(n2, n2));
  Matrix N = T12 * C.bottomRightCorner(n2, n2);
  C.topRightCorner(h, n2) -= TimesQuasiTriangularTransposed(N, T22);
  SteinSylvesterRec(T11, T22, C.topRightCorner(h, n2));
  Matrix W = QuasiTriangularTimes(T11, C.topRightCorner(h, n2));
  W += 0.5 * N;
  Syr2kUpper(-1.0, Matrix(T12), W, C.topLeftCorner(h, h));
  SteinSymRec(T11, C.topLeftCorner(h, h));
}

// J M J with J the reversal permutation.
Matrix Reverse(const ConstMatrixRef& M) { return M.reverse(); }

}  // namespace

void SolveSylvesterTriangular(ConstMatrixRef T1, ConstMatrixRef T2, MatrixRef C) {
  SylvesterRec(T1, T2, C);
}

void SolveSteinSylvesterTriangular(ConstMatrixRef T1, ConstMatrixRef T2, MatrixRef C) {
  SteinSylvesterRec(T1, T2, C);
}

void SolveLyapunovTriangular(ConstMatrixRef T, MatrixRef C, bool symmetric) {
  if (!symmetric) return SylvesterRec(T, T, C);
  LyapunovSymRec(T, C);
  MirrorUpper(C);
}

void SolveSteinTriangular(ConstMatrixRef T, MatrixRef C, bool symmetric) {
  if (!symmetric) return SteinSylvesterRec(T, T, C);
  SteinSymRec(T, C);
  MirrorUpper(C);
}

// T^T X + X T = C  <=>  S Y + Y S^T = J C J with S = J T^T J (upper quasi-triangular), Y = J X J.
void SolveLyapunovTriangularTransposed(ConstMatrixRef T, MatrixRef C, bool symmetric) {
  const Matrix S = Reverse(T.transpose());
  Matrix Y = Reverse(C);
  SolveLyapunovTriangular(S, Y, symmetric);
  C = Reverse(Y);
}

void SolveSteinTriangularTransposed(ConstMatrixRef T, MatrixRef C, bool symmetric) {
  const Matrix S = Reverse(T.transpose());
  Matrix Y = Reverse(C);
  SolveSteinTriangular(S, Y, symmetric);
  C = Reverse(Y);
}

}  // namespace covprop::internal
