#pragma once
/// \file
/// Internal: the sparse times dense product of the low-rank solvers (solvers/src/
/// low_rank_product.cpp; docs/low-rank-adi.md, "Sparse products").

#include "covprop/core/types.hpp"
#include "covprop/solvers/low_rank.hpp"  // SparseMatrix

namespace covprop::internal::lr {

/// Y = S X for a compressed column-major sparse S (n x n') and a dense X (n' x k); Y is n x k
/// (a column block of a larger matrix is fine). The same sums in the same order as Eigen's
/// `S * X` (bitwise identical results), but with up to 8 columns of X per pass over S. An
/// uncompressed S goes to Eigen's product.
void SparseTimesDense(const SparseMatrix& S, const Eigen::Ref<const Matrix>& X,
                      Eigen::Ref<Matrix> Y);

}  // namespace covprop::internal::lr
