#include "covprop/solvers/internal/bartels_stewart.hpp"

#include <algorithm>
#include <cstddef>
#include <limits>

#include "covprop/solvers/internal/huge_pages.hpp"
#include "covprop/solvers/internal/symmetric_products.hpp"
#include "covprop/solvers/internal/triangular.hpp"

// dtrmm_ and dsyrk_ are declared by Eigen's BLAS binding (Eigen/src/misc/blas.h), which the
// library's EIGEN_USE_BLAS pulls in.
#ifndef EIGEN_USE_BLAS
#error "covprop's solvers are built with EIGEN_USE_BLAS"
#endif

extern "C" {
// LAPACK: Cholesky factorization.
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info,
             std::size_t uplo_len);
}

namespace covprop::internal {
namespace {

void MirrorUpperToLower(Matrix* C) {
  const Eigen::Index n = C->rows();
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j + 1; i < n; ++i) (*C)(i, j) = (*C)(j, i);
}

}  // namespace

// C = X Y^T for a product known to be symmetric: only the block upper triangle is computed
// (by column panels, each one dgemm through EIGEN_USE_BLAS), then mirrored. About 60% of the
// flops of the full product at n = 1000.
void SymmetricProductXYt(const Matrix& X, const Matrix& Y, Matrix* C) {
  const Eigen::Index n = X.rows(), k = X.cols();
  ResizeUninitialized(C, n, n);
  const Eigen::Index panel = n <= 256 ? n : 128;
  for (Eigen::Index j = 0; j < n; j += panel) {
    const Eigen::Index w = std::min(panel, n - j);
    const Eigen::Index rows = j + w;  // rows 0 .. j+w-1 of these columns lie on/above the diagonal
    C->block(0, j, rows, w).noalias() = X.topRows(rows) * Y.middleRows(j, w).transpose();
    (void)k;
  }
  MirrorUpperToLower(C);
}

// C = A^T B for a product known to be symmetric (upper block triangle, then mirrored).
void SymmetricProductAtB(const Matrix& A, const Matrix& B, Matrix* C) {
  const Eigen::Index n = A.cols();
  ResizeUninitialized(C, n, n);
  const Eigen::Index panel = n <= 256 ? n : 128;
  for (Eigen::Index j = 0; j < n; j += panel) {
    const Eigen::Index w = std::min(panel, n - j);
    const Eigen::Index rows = j + w;
    C->block(0, j, rows, w).noalias() = A.leftCols(rows).transpose() * B.middleCols(j, w);
  }
  MirrorUpperToLower(C);
}

namespace {

// C = -U^T Q U from R^T R = Q + shift I (R upper, in *R_and_C): M = R U (dtrmm, into *M), then
// C = -(M^T M) + shift I (dsyrk, upper triangle, into the buffer of R). U^T U = I to rounding,
// so the shift comes off exactly enough: the error is shift * ||U^T U - I||, far below
// eps ||Q||. n^3 + n^3 flops instead of the 2 n^3 + 1.2 n^3 of W = Q U, U^T W.
void TransformByFactor(const Matrix& U, double shift, Matrix* R_and_C, Matrix* M) {
  const int n = static_cast<int>(U.rows());
  ResizeUninitialized(M, n, n);
  *M = U;
  const double one = 1.0, minus_one = -1.0, zero = 0.0;
  dtrmm_("L", "U", "N", "N", &n, &n, &one, R_and_C->data(), &n, M->data(), &n);
  dsyrk_("U", "T", &n, &n, &minus_one, M->data(), &n, &zero, R_and_C->data(), &n);
  R_and_C->diagonal().array() += shift;
}

// P = U X U^T for a PSD X (upper triangle read, in *X): R^T R = X + s I by dpotrf into *F with a
// rounding-level shift s (so that a singular PSD X factors too), then M = U R^T (dtrmm, into
// *X) and P = M M^T - s I (dsyrk, into *F). False, with *X untouched, when X + s I is not
// positive definite (X not PSD to rounding): the caller takes the general route. n^3 / 3 +
// n^3 + n^3 flops instead of 2 n^3 + 1.2 n^3.
bool BackTransformByFactor(const Matrix& U, Matrix* X, Matrix* F) {
  const int n = static_cast<int>(U.rows());
  double dmax = 0.0;
  for (int i = 0; i < n; ++i) {
    const double d = (*X)(i, i);
    if (!(d >= 0.0)) return false;  // a negative (or NaN) diagonal: not PSD
    dmax = std::max(dmax, d);
  }
  if (!(dmax > 0.0)) return false;
  // ||X||_2 >= max X_ii: the shift is rounding-level relative to X.
  const double shift = 64.0 * n * std::numeric_limits<double>::epsilon() * dmax;
  ResizeUninitialized(F, n, n);
  for (int j = 0; j < n; ++j) {
    std::copy_n(X->data() + static_cast<std::size_t>(j) * n, j + 1,
                F->data() + static_cast<std::size_t>(j) * n);
    (*F)(j, j) += shift;
  }
  int info = 0;
  dpotrf_("U", &n, F->data(), &n, &info, 1);
  if (info != 0) return false;
  *X = U;
  const double one = 1.0, zero = 0.0;
  dtrmm_("R", "U", "T", "N", &n, &n, &one, F->data(), &n, X->data(), &n);
  dsyrk_("U", "N", &n, &n, &one, X->data(), &n, &zero, F->data(), &n);
  F->diagonal().array() -= shift;
  MirrorUpperToLower(F);
  return true;
}

}  // namespace

void BartelsStewartSolve(bool continuous, const Matrix& T, const Matrix* U, const Eigen::Ref<const Matrix>& Q,
                         bool symmetric, Matrix* P, Matrix* work,
                         const BartelsStewartHints& hints) {
  const Eigen::Index n = T.rows();
  // Diagonal F (decoupled first-order shaping filters, random walks): the operator is diagonal
  // and P_ij = -Q_ij / (f_i + f_j), resp. Q_ij / (1 - a_i a_j), in O(n^2).
  if (!U && T.isDiagonal(0.0)) {
    if (P->data() == Q.data()) {  // in place: each entry is read before it is written
      const Vector d = T.diagonal();
      for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = 0; i < n; ++i)
          (*P)(i, j) = continuous ? -(*P)(i, j) / (d(i) + d(j)) : (*P)(i, j) / (1.0 - d(i) * d(j));
      return;
    }
    const Vector d = T.diagonal();
    ResizeUninitialized(P, n, n);
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = 0; i < n; ++i)
        (*P)(i, j) = continuous ? -Q(i, j) / (d(i) + d(j)) : Q(i, j) / (1.0 - d(i) * d(j));
    return;
  }
  if (!U) {
    // T already quasi-triangular: C = -Q, solved in place in P.
    if (P->data() != Q.data()) {
      ResizeUninitialized(P, n, n);
      *P = Q;
    }
    *P = -*P;
    if (continuous) SolveLyapunovTriangular(T, *P, symmetric);
    else SolveSteinTriangular(T, *P, symmetric);
    return;
  }
  // Two n x n buffers in all (P and the workspace), in an order that lets P alias Q: every
  // fresh buffer costs first-touch page faults worth half a dgemm at n = 1000.
  Matrix local;
  Matrix& W = work ? *work : local;
  // C = -U^T Q U lands in S; F is the other buffer.
  Matrix* S = P;
  Matrix* F = &W;
  const bool by_factor = symmetric && hints.q_factor != nullptr;
  if (by_factor) {
    if (hints.q_factor != &W) {
      ResizeUninitialized(&W, n, n);
      W = *hints.q_factor;
    }
    TransformByFactor(*U, hints.q_shift, &W, P);  // Q is not read: P may alias it
    S = &W;
    F = P;
  } else {
    ResizeUninitialized(&W, n, n);
    W.noalias() = -Q * (*U);  // Q is not read after this product
    ResizeUninitialized(P, n, n);
    // U^T W is symmetric for symmetric Q (U^T W = W^T U).
    if (symmetric) SymmetricProductAtB(*U, W, P);
    else P->noalias() = U->transpose() * W;
  }
  // T X + X T^T = C, resp. T X T^T - X = C, with P = U X U^T. The symmetric kernels read only
  // the upper triangle of C.
  if (continuous) SolveLyapunovTriangular(T, *S, symmetric);
  else SolveSteinTriangular(T, *S, symmetric);
  Matrix* result = S;
  if (symmetric && hints.solution_psd && BackTransformByFactor(*U, S, F)) {
    result = F;
  } else {
    F->noalias() = (*U) * (*S);  // U X
    if (symmetric) SymmetricProductXYt(*F, *U, S);  // (U X) U^T, symmetric
    else S->noalias() = (*F) * U->transpose();
  }
  if (result != P) P->swap(*result);  // the two buffers trade places; no copy
}

}  // namespace covprop::internal
