#include "covprop/solvers/internal/bartels_stewart.hpp"

#include <algorithm>

#include "covprop/solvers/internal/huge_pages.hpp"
#include "covprop/solvers/internal/symmetric_products.hpp"
#include "covprop/solvers/internal/triangular.hpp"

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

void BartelsStewartSolve(bool continuous, const Matrix& T, const Matrix* U, const Matrix& Q,
                         bool symmetric, Matrix* P, Matrix* work) {
  const Eigen::Index n = T.rows();
  // Diagonal F (decoupled first-order shaping filters, random walks): the operator is diagonal
  // and P_ij = -Q_ij / (f_i + f_j), resp. Q_ij / (1 - a_i a_j), in O(n^2).
  if (!U && T.isDiagonal(0.0)) {
    const Vector d = T.diagonal();
    if (P->data() == Q.data()) {  // in place: each entry is read before it is written
      for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = 0; i < n; ++i)
          (*P)(i, j) = continuous ? -(*P)(i, j) / (d(i) + d(j)) : (*P)(i, j) / (1.0 - d(i) * d(j));
      return;
    }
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
  ResizeUninitialized(&W, n, n);
  W.noalias() = Q * (*U);  // Q is not read after this product
  ResizeUninitialized(P, n, n);
  // C = -U^T Q U, symmetric for symmetric Q (U^T W = W^T U); the sign is folded into the solve
  // by solving for -X below.
  if (symmetric) SymmetricProductAtB(*U, W, P);
  else P->noalias() = U->transpose() * W;
  // T Y + Y T^T = U^T Q U gives X = -Y (continuous); T Y T^T - Y = U^T Q U gives X = -Y.
  if (continuous) SolveLyapunovTriangular(T, *P, symmetric);
  else SolveSteinTriangular(T, *P, symmetric);
  W.noalias() = -(*U) * (*P);  // U X with X = -Y
  if (symmetric) SymmetricProductXYt(W, *U, P);  // (U X) U^T, symmetric
  else P->noalias() = W * U->transpose();
}

}  // namespace covprop::internal
