#include "covprop/solvers/internal/bartels_stewart.hpp"

#include <algorithm>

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
  C->resize(n, n);
  const Eigen::Index panel = n <= 256 ? n : 192;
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
  C->resize(n, n);
  const Eigen::Index panel = n <= 256 ? n : 192;
  for (Eigen::Index j = 0; j < n; j += panel) {
    const Eigen::Index w = std::min(panel, n - j);
    const Eigen::Index rows = j + w;
    C->block(0, j, rows, w).noalias() = A.leftCols(rows).transpose() * B.middleCols(j, w);
  }
  MirrorUpperToLower(C);
}

void BartelsStewartSolve(bool continuous, const Matrix& T, const Matrix* U, const Matrix& Q,
                         bool symmetric, Matrix* P) {
  const Eigen::Index n = T.rows();
  // Diagonal F (decoupled first-order shaping filters, random walks): the operator is diagonal
  // and P_ij = -Q_ij / (f_i + f_j), resp. Q_ij / (1 - a_i a_j), in O(n^2).
  if (!U && T.isDiagonal(0.0)) {
    const Vector d = T.diagonal();
    P->resize(n, n);
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = 0; i < n; ++i)
        (*P)(i, j) = continuous ? -Q(i, j) / (d(i) + d(j)) : Q(i, j) / (1.0 - d(i) * d(j));
    return;
  }
  Matrix C(n, n);
  if (U) {
    // C = -U^T Q U. For symmetric Q: W = Q U, then U^T W = W^T U is symmetric.
    const Matrix W = Q * (*U);
    if (symmetric) {
      SymmetricProductAtB(*U, W, &C);  // U^T (Q U)
      C = -C;
    } else {
      C.noalias() = -(U->transpose() * W);
    }
  } else {
    C = -Q;
  }
  if (continuous) SolveLyapunovTriangular(T, C, symmetric);
  else SolveSteinTriangular(T, C, symmetric);
  if (U) {
    const Matrix W = (*U) * C;
    if (symmetric) SymmetricProductXYt(W, *U, P);  // (U X) U^T, symmetric
    else P->noalias() = W * U->transpose();
  } else {
    *P = std::move(C);
  }
}

}  // namespace covprop::internal
