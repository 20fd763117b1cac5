#pragma once
/// \file
/// Bartels-Stewart on a real Schur form. Internal: use LyapunovSolver.

#include "covprop/core/types.hpp"

namespace covprop::internal {

/// Solves \f$F P + P F^T + Q = 0\f$ (continuous) or \f$P = F P F^T + Q\f$ (discrete) with
/// \f$F = U T U^T\f$ in real Schur form: \f$C = -U^T Q U\f$, the quasi-triangular solve, then
/// \f$P = U X U^T\f$. U == nullptr means U = I (F already quasi-triangular). With symmetric = true
/// Q must be symmetric; only half of the triangular work is done and P is exactly symmetric.
/// P may alias Q. `work` (optional, resized to n x n) is the one other n x n buffer the solve
/// needs; a caller that solves repeatedly passes the same one to avoid fresh allocations.
void BartelsStewartSolve(bool continuous, const Matrix& T, const Matrix* U, const Matrix& Q,
                         bool symmetric, Matrix* P, Matrix* work = nullptr);

}  // namespace covprop::internal
