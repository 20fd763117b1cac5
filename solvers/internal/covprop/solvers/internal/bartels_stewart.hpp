#pragma once
/// \file
/// Bartels-Stewart on a real Schur form. Internal: use LyapunovSolver.

#include "covprop/core/types.hpp"

namespace covprop::internal {

/// What a caller knows that makes the transformations cheaper (both optional).
struct BartelsStewartHints {
  /// Upper Cholesky factor R of \f$Q + s I\f$ (\f$R^T R = Q + s I\f$, s = q_shift), or nullptr.
  /// With it, \f$C = -U^T Q U = -(R U)^T (R U) + s I\f$: one triangular and one symmetric
  /// rank-n product (2 n^3 flops) instead of a full and a half product (3.2 n^3). It may be the
  /// `work` buffer itself (its contents are consumed). Used only with symmetric = true.
  const Matrix* q_factor = nullptr;
  double q_shift = 0.0;
  /// P is expected positive semidefinite (stable, Q PSD): P = U X U^T is formed as
  /// \f$(U R^T)(U R^T)^T - s I\f$ from the Cholesky factor of \f$X + s I\f$ (s rounding-level)
  /// when that factorization succeeds, else by the general route. Exactly symmetric either way.
  bool solution_psd = false;
};

/// Solves \f$F P + P F^T + Q = 0\f$ (continuous) or \f$P = F P F^T + Q\f$ (discrete) with
/// \f$F = U T U^T\f$ in real Schur form: \f$C = -U^T Q U\f$, the quasi-triangular solve, then
/// \f$P = U X U^T\f$. U == nullptr means U = I (F already quasi-triangular). With symmetric = true
/// Q must be symmetric; only half of the triangular work is done and P is exactly symmetric.
/// P may alias Q. `work` (optional, resized to n x n) is the one other n x n buffer the solve
/// needs; a caller that solves repeatedly passes the same one to avoid fresh allocations.
void BartelsStewartSolve(bool continuous, const Matrix& T, const Matrix* U, const Eigen::Ref<const Matrix>& Q,
                         bool symmetric, Matrix* P, Matrix* work = nullptr,
                         const BartelsStewartHints& hints = {});

}  // namespace covprop::internal
