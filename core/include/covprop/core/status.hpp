#pragma once
/// \file
/// The one outcome vocabulary of covprop (`docs/architecture.md#api-vocabulary`).
///
/// Every computation that can fail numerically reports a Status in its `...Summary` together
/// with a one-line `message`; it never throws for a numerical outcome. Bad input (a malformed
/// file, a wrong dimension, a non-finite entry, invalid options) throws covprop::InputError
/// instead (error.hpp).

#include <string>
#include <vector>

namespace covprop {

/// Outcome of a solve, a propagation, a discretization, an update or an analysis.
/// Each API documents which of these it can return.
enum class Status {
  kSuccess,              ///< done; see the summary's warnings
  kNoUniqueSolution,     ///< the equation has no unique solution (Lyapunov: l_i + l_j ~ 0 or
                         ///< l_i l_j ~ 1; low-rank: singular A)
  kUnstable,             ///< the method needs a stable operator and found an unstable mode
  kSingular,             ///< a matrix that must be nonsingular is singular (E, a shifted system)
  kNotPositiveDefinite,  ///< a matrix that must be positive definite is not (H P H^T + R)
  kNotConverged,         ///< an iteration or step cap was reached before the goal
  kStepTooSmall,         ///< adaptive step control asked for a step below its minimum
  kNotApplicable,        ///< the chosen method cannot treat this problem
  kOverflow,             ///< a non-finite value appeared (e.g. an unstable model over a long time)
  kNumericalFailure,     ///< a LAPACK/SuiteSparse failure or a non-finite intermediate
  kOutOfMemory,          ///< a factorization ran out of memory
  kCancelled,            ///< cancellation was requested (CancellationToken or SIGINT)
};

/// "success", "no-unique-solution", "unstable", "singular", "not-positive-definite",
/// "not-converged", "step-too-small", "not-applicable", "overflow", "numerical-failure",
/// "out-of-memory", "cancelled".
const char* ToString(Status status);
/// Parses a name as printed by ToString; false (and *status unchanged) on anything else.
bool FromString(const std::string& text, Status* status);
/// Every status name, in declaration order.
std::vector<std::string> StatusNames();

}  // namespace covprop
