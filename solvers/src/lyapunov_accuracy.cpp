// What is known about the accuracy of a computed P: iterative refinement with residuals in
// double-double arithmetic, the relative residual of the result and the condition estimate.
#include "covprop/solvers/lyapunov.hpp"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "covprop/core/extended_precision.hpp"
#include "covprop/solvers/internal/condition.hpp"
#include "covprop/solvers/internal/lyapunov_impl.hpp"
#include "covprop/core/internal/symmetric.hpp"

namespace covprop {

using internal::lyapunov::Num;

// Iterative refinement: R = residual of the original equation in double-double; the correction
// solves the same operator with right-hand side R (through E^{-1} for the generalized form).
// On an ill-conditioned equation the computed correction can be as large as P itself and carry
// a backward error far above P's own (the first solve is backward stable, a correction of that
// size is not): a correction that changes P by more than kLargeCorrection relative is kept only
// when the residual it leaves is smaller, so refinement never raises the residual above that of
// the unrefined solve (docs/solvers.md, "Refinement").
void LyapunovSolver::Impl::Refine(LyapunovMethod method, const ConstMatrixRef& Q, bool symmetric,
                                  Matrix* P) {
  constexpr double kLargeCorrection = 1e-3;
  int steps = options.refinement_steps;
  if (steps < 0) {
    const bool schur_based = method == LyapunovMethod::kBartelsStewart;
    steps = (schur_based && n <= options.refinement_auto_limit) ? 2 : 0;
  }
  if (steps == 0 || n == 0) return;
  const Matrix* Ep = generalized ? &E : nullptr;
  // The double-double residual (core/extended_precision.hpp) takes a Matrix: Q is copied once
  // here, beside the O(n^3) double-double work of each step.
  const Matrix q(Q);
  const auto residual = [&](const Matrix& X) {
    return IsContinuous() ? ContinuousResidualExtended(A, X, q, Ep)
                          : DiscreteResidualExtended(A, X, q, Ep);
  };
  Matrix R = residual(*P);
  double rnorm = R.norm();
  Matrix before;
  for (int k = 0; k < steps; ++k) {
    if (!std::isfinite(rnorm) || rnorm == 0.0) break;
    Matrix D;
    int iterations = 0;
    std::vector<std::string> ignored;
    std::string message;
    if (SolveCore(method, TransformQ(R), symmetric, &D, &iterations, &ignored, &message) !=
        Status::kSuccess)
      break;
    const double dnorm = D.norm();
    const bool large = !(dnorm <= kLargeCorrection * P->norm());  // NaN counts as large
    if (large) before = *P;
    *P += D;
    if (symmetric) Symmetrize(P);
    bool last = k + 1 == steps || dnorm <= std::numeric_limits<double>::epsilon() * P->norm();
    if (large || !last) {
      Matrix next = residual(*P);
      const double next_norm = next.norm();
      if (large && !(next_norm < rnorm)) {  // the correction is noise: undo it
        P->swap(before);
        break;
      }
      const bool stalled = !(next_norm < rnorm);  // a small correction that did not help
      R.swap(next);
      rnorm = next_norm;
      if (stalled) last = true;
    }
    summary.iterations += iterations;
    block_residual_valid = false;
    ++summary.refinement_steps;
    if (last) break;
  }
}

void LyapunovSolver::Impl::AssessAccuracy(const ConstMatrixRef& Q, const Matrix& P) {
  const bool block = summary.method == LyapunovMethod::kBlockTriangular;
  if (block && block_residual_valid)
    summary.relative_residual = block_residual;
  else if (options.compute_residual)
    summary.relative_residual =
        internal::RelativeResidual(kind, A, Q, P, generalized ? &E : nullptr, &work);
  else
    summary.relative_residual = std::numeric_limits<double>::quiet_NaN();
  int want = options.estimate_condition;
  // The estimate needs a dense Schur form: automatic only for the dense methods.
  if (want < 0) want = (!block && n <= options.condition_auto_limit) ? 1 : 0;
  if (want == 1 && n > 0) {
    // The estimate works in the Schur basis; iterative methods may not have one yet.
    std::string error;
    if (EnsureSchurVectors(&error)) {
      const double sep = internal::EstimateSep(IsContinuous(), schur.T);
      const double tnorm = schur.T.cwiseAbs().colwise().sum().maxCoeff();
      const double lnorm = IsContinuous() ? 2.0 * tnorm : tnorm * tnorm + 1.0;
      summary.sep_estimate = sep;
      summary.rcond_estimate = lnorm > 0 ? sep / lnorm : 1.0;
      if (summary.rcond_estimate < 1e-10)
        summary.warnings.push_back("the equation is ill-conditioned (rcond estimate " +
                                   Num(summary.rcond_estimate) +
                                   "): the forward error may be large");
    }
  }
}

}  // namespace covprop
