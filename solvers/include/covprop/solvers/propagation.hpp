#pragma once
/// \file
/// Dense covariance propagation of a discrete-time model: \f$P_{k+1} = \Phi P_k \Phi^T + Q_d\f$.
///
/// For a stable \f$\Phi\f$ (spectral radius < 1) the iterates converge linearly, with rate
/// \f$\rho(\Phi)^2\f$, to the steady state of the Stein equation \f$P = \Phi P \Phi^T + Q_d\f$
/// (LyapunovSolver with EquationKind::kDiscrete). docs/discretization.md has the details.

#include <string>
#include <vector>

#include "covprop/core/cancel.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"

namespace covprop {

/// The propagation kernels: the three Propagate() takes (kAuto, kDense, kBlockSparse) and the
/// four a PropagationSummary reports (never kAuto).
enum class PropagationMethod {
  kAuto,          ///< block-sparse when P0 and Qd are exactly symmetric and the detected
                  ///< structure saves at least half the dense flops; dense otherwise
  kDense,         ///< the dense reference (two n x n products per step)
  kBlockSparse,   ///< the block-sparse kernel (needs exactly symmetric P0 and Qd)
  /// Reported only: the block-sparse kernel ran its head/diagonal-tail form on a dense P
  /// (BlockPropagatorOptions::diagonal_tail; docs/propagation.md).
  kDiagonalTail,
  /// Reported only: SquareRootPropagator (square_root.hpp) propagated a factor S, P = S S^T.
  kSquareRoot,
};
/// "auto", "dense", "block-sparse", "diagonal-tail", "square-root".
const char* ToString(PropagationMethod method);
/// Parses a name as printed by ToString; false (and *method unchanged) on anything else.
bool FromString(const std::string& text, PropagationMethod* method);
/// Every method name, in declaration order.
std::vector<std::string> PropagationMethodNames();

/// What a propagation did.
struct PropagationSummary {
  Status status = Status::kSuccess;
  std::string message;      ///< one line; why it stopped early
  long long steps = 0;      ///< steps completed (the requested number on success)
  double seconds = 0.0;     ///< time of the loop
  double seconds_per_step = 0.0;  ///< seconds / steps (0 when no step was taken)
  /// Both P0 and Qd were exactly symmetric; P is then kept exactly symmetric.
  bool symmetric = true;
  /// \f$\|P - P^T\|_F / \|P\|_F\f$ of the returned P (0 for P = 0).
  double relative_asymmetry = 0.0;
  std::vector<std::string> warnings;
  /// Kernel that ran: kDense, kBlockSparse, kDiagonalTail or kSquareRoot (never kAuto).
  PropagationMethod method = PropagationMethod::kDense;
  /// The block partition the block-sparse kernel used (empty for the dense kernel).
  std::vector<Eigen::Index> block_sizes;
};

/// Settings of Propagate(); the defaults pick the fastest exact kernel.
struct PropagationOptions {
  /// kAuto, kDense or kBlockSparse (kBlockSparse runs the head/diagonal-tail form when Phi has
  /// that structure, as kAuto does).
  PropagationMethod method = PropagationMethod::kAuto;
  /// Partition for the block-sparse kernel; empty: DetectPartition(Phi) (block_sparse.hpp).
  /// Sizes >= 0; their sum must be n (checked by Propagate(), which knows n).
  std::vector<Eigen::Index> block_sizes;
  /// Threads of the block-sparse kernel for large n: 0 = TBB's default (all cores), 1 = serial,
  /// k > 1 = at most k (the result is bitwise the same with any thread count).
  int num_threads = 0;
  /// Per-call cancellation (core/cancel.hpp): a cancelled token (or the process-wide request)
  /// stops the run with Status::kCancelled at the next check.
  CancellationToken cancel;

  /// False (and a one-line reason naming the field in *error, if not null) for a method that
  /// is only reported (kDiagonalTail, kSquareRoot), a negative block size or num_threads < 0.
  bool IsValid(std::string* error) const;
};

/// Applies \f$P \leftarrow \Phi P \Phi^T + Q_d\f$ `steps` times, in place.
///
/// Buffers are allocated once before the loop. When P0 and Qd are exactly symmetric, each new
/// iterate is symmetrized (an O(n^2) average of the two triangles), so rounding never makes P
/// drift from symmetry; otherwise the recursion is applied as given, with a warning. When an
/// iterate has a non-finite entry (overflow of an unstable Phi) the loop stops, P keeps the last
/// finite iterate and the status is kOverflow.
///
/// Requirements (else covprop::InputError): Phi n x n with n >= 1, Qd and *P n x n, all
/// entries finite, steps >= 0, P not null. steps = 0 leaves P unchanged.
PropagationSummary Propagate(const Matrix& Phi, const Matrix& Qd, Matrix* P, long long steps);

/// The argument checks every propagation entry point shares: P not null, Phi n x n with n >= 1,
/// Qd and *P n x n, steps >= 0, all entries finite; else covprop::InputError naming the problem.
void RequirePropagationInputs(const Matrix& Phi, const Matrix& Qd, const Matrix* P,
                              long long steps);

/// As above with a choice of kernel. The block-sparse kernel (block_propagation.hpp) gives the
/// dense result to rounding (~1e-15 relative) and keeps P exactly symmetric. Throws
/// covprop::InputError as above, for invalid options ("PropagationOptions: ..."), for
/// block_sizes not summing to n, and for kBlockSparse with a P0 or Qd that is not exactly
/// symmetric.
PropagationSummary Propagate(const Matrix& Phi, const Matrix& Qd, Matrix* P, long long steps,
                             const PropagationOptions& options);

}  // namespace covprop
