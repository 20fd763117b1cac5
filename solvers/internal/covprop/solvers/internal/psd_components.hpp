#pragma once
/// \file
/// Positive-semidefiniteness test of a symmetric Q by connected components of its graph.
/// Internal: the one PSD test of LyapunovSolver (dense Q) and the block-triangular solver
/// (Q's nonzero lists).

#include "covprop/core/internal/graph.hpp"
#include "covprop/core/types.hpp"

namespace covprop::internal {

/// True iff \f$Q_{gg} + \delta I\f$ is positive definite for every set g of `sets` (the
/// connected components of Q's graph, for which this is the same as for all of Q): a scalar
/// test for a single state, one LAPACK Cholesky (dpotrf) per larger set, factorized in *work
/// (resized as needed; a set of all n states is one copy of Q and one dpotrf). When that
/// single-set factorization succeeds, *work_is_factor (if given) is set: *work then holds the
/// upper Cholesky factor R of \f$Q + \delta I\f$ (\f$R^T R = Q + \delta I\f$; below the
/// diagonal, Q's own entries), which the caller may reuse.
bool ShiftedCholeskyByComponents(const Eigen::Ref<const Matrix>& Q, DisjointSets* sets, double delta, Matrix* work,
                                 bool* work_is_factor = nullptr);

/// \f$Q + \delta I\f$ positive definite, tested on the connected components of the graph of
/// the symmetric Q (ShiftedCholeskyByComponents). The graph comes from `nonzeros` (Q's exact
/// nonzeros by columns, from a scan the caller made anyway) or, when null, from Q's upper
/// triangle, where a column that touches the connected prefix 0..c-1 joins it at its first
/// nonzero (a dense Q costs O(n) per column before the Cholesky). delta < 0 means the
/// rounding-level default 64 n eps ||Q||_1. work and work_is_factor as above.
bool PsdByComponents(const Eigen::Ref<const Matrix>& Q, double delta, Matrix* work, bool* work_is_factor = nullptr,
                     const SparsityPattern* nonzeros = nullptr);

}  // namespace covprop::internal
