#pragma once
/// \file
/// Dense kernels of the block back-substitution (internal): small block products and the
/// solve of one block pair of P in the Schur bases of its two diagonal blocks.
/// docs/block-triangular.md ("Kernels").

namespace covprop::internal {

/// C (m x n, leading dimension ldc) += alpha op(A) op(B), op(X) = X or X^T (ta, tb), inner
/// size k. A is stored m x k (lda) or, transposed, k x m; B is k x n (ldb) or n x k. Plain
/// loops below 4096 multiply-adds, Eigen (BLAS) above.
void AddProduct(int m, int n, int k, double alpha, const double* A, int lda, bool ta,
                const double* B, int ldb, bool tb, double* C, int ldc);

/// Solves (alpha T + beta I) y = r in place (y := solution), T m x m quasi-upper-triangular
/// (real Schur form, leading dimension m).
void SolveShiftedQuasiTriangular(int m, const double* T, double alpha, double beta, double* y);

/// One block pair (i, j) of P: on entry C (mi x mj, column-major) = Q_ij + forcing, on exit
/// X solving A_ii X + X A_jj^T = -C (continuous) or A_ii X A_jj^T - X = -C (discrete), where
/// A_ii = Ui Ti Ui^T and A_jj = Uj Tj Uj^T are real Schur forms (1 x 1 blocks: T = a, U = 1).
/// same_block (i == j): C is symmetric and X is returned exactly symmetric. work: 2 mi mj
/// doubles.
void SolveBlockPair(bool continuous, bool same_block, int mi, const double* Ti, const double* Ui,
                    int mj, const double* Tj, const double* Uj, double* C, double* work);

}  // namespace covprop::internal
