#pragma once
/// \file
/// Continuous-time propagation of the mean and covariance of \f$\dot x = F(t) x + G(t) w\f$:
/// \f[ \dot\mu = F\mu \quad\text{(seed eq. 4.97: } \mu(t) = \Phi(t, t_0)\mu(t_0)\text{)},\qquad
///     \dot P = F P + P F^T + G Q_c G^T . \f]
/// - Time-invariant models: exact (to rounding) through Van Loan steps,
///   \f$P(t+\Delta) = \Phi P \Phi^T + Q_d\f$, \f$\mu(t+\Delta) = \Phi\mu\f$ (eq. 4.103).
/// - Piecewise-constant F(t), W(t) (a trajectory: one operating point per step): exact per
///   segment, one Van Loan discretization per segment.
/// - Smoothly time-varying F(t): an adaptive embedded Runge-Kutta 5(4) (Dormand-Prince) with
///   error control on (P, mu), never stepping across a given breakpoint (docs/analysis.md).

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "covprop/core/cancel.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/discretization.hpp"

namespace covprop {

/// The model at time t: F(t) (n x n) and W(t) = G(t) Q_c(t) G(t)^T (n x n, symmetric PSD).
/// Called with preallocated n x n matrices; it must fill both.
using TimeVaryingModel = std::function<void(double t, Matrix* F, Matrix* W)>;

/// Options of PropagateAdaptive(). Defaults in brackets.
struct AdaptiveOptions {
  /// Per entry, the local error estimate e_ij must satisfy
  /// |e_ij| <= abs_tol + rel_tol * max(|y_ij|, |y_ij new|) (RMS over the entries) [1e-9].
  double rel_tol = 1e-9;
  /// Absolute tolerance, in the units of P (and mu) [1e-12].
  double abs_tol = 1e-12;
  /// First step; 0 picks one from ||F(t0)|| [0].
  double initial_step = 0.0;
  /// Smallest step before giving up with kStepTooSmall [1e-12 * (t1 - t0)]; 0 = that default.
  double min_step = 0.0;
  /// Largest step [infinity].
  double max_step = std::numeric_limits<double>::infinity();
  /// Accepted steps before Status::kNotConverged [1'000'000].
  long long max_steps = 1000000;
  /// Times in (t0, t1) where F or W may jump (e.g. trajectory epochs): no step crosses one.
  std::vector<double> breakpoints;
  /// Symmetrize P after every accepted step [true].
  bool symmetrize = true;

  /// True when the options are consistent; otherwise false and a one-line reason naming the
  /// field in *error (if not null).
  /// Per-call cancellation (core/cancel.hpp): a cancelled token (or the process-wide request)
  /// stops the run with Status::kCancelled at the next check.
  CancellationToken cancel;
  bool IsValid(std::string* error) const;
};

/// Result of a propagation: kSuccess, kOverflow (a non-finite value; a failed discretization),
/// kNotConverged (max_steps), kStepTooSmall (adaptive) or kCancelled.
struct ContinuousPropagationSummary {
  Status status = Status::kSuccess;
  std::string message;  ///< one line when status is not kSuccess
  double t = 0.0;       ///< time reached (t1 on success)
  Matrix P;             ///< covariance at t
  Vector mean;          ///< mean at t (empty when no mean was given)
  long long steps = 0;     ///< accepted steps (adaptive) or discretizations (Van Loan paths)
  long long rejected = 0;  ///< rejected steps (adaptive)
  double seconds = 0.0;    ///< wall time of the propagation, s (argument checks excluded)
  /// The Van Loan paths' discretization warnings (each distinct text once); none from the
  /// adaptive integrator so far.
  std::vector<std::string> warnings;
};

/// Exact propagation of a time-invariant model from t = 0 to `duration` in `steps` equal Van
/// Loan steps (steps >= 1; all steps share one Phi, Qd). `mean0` may be empty.
/// Throws covprop::InputError on bad sizes, non-finite input, duration <= 0, steps < 1.
ContinuousPropagationSummary PropagateTimeInvariant(
    const Matrix& F, const Matrix& G, const Matrix& Qc, const Matrix& P0, const Vector& mean0,
    double duration, long long steps = 1, const DiscretizationOptions& options = {});

/// Exact propagation for F, W constant on each segment [times[k], times[k+1]): the model is
/// evaluated at times[k] (zero-order hold) and discretized over the segment by Van Loan.
/// `times` strictly increasing, at least 2 entries.
ContinuousPropagationSummary PropagatePiecewiseConstant(
    const TimeVaryingModel& model, const std::vector<double>& times, const Matrix& P0,
    const Vector& mean0, const DiscretizationOptions& options = {});

/// Adaptive Dormand-Prince 5(4) integration of (mu, P) from t0 to t1 > t0. Throws
/// covprop::InputError for invalid options ("AdaptiveOptions: ..."), bad sizes or times.
ContinuousPropagationSummary PropagateAdaptive(const TimeVaryingModel& model, double t0,
                                              double t1, const Matrix& P0, const Vector& mean0,
                                              const AdaptiveOptions& options = {});

/// Discrete mean propagation mu_k = Phi mu_{k-1} (eq. 4.103), `steps` times, in place.
void PropagateMean(const Matrix& Phi, Vector* mean, long long steps = 1);

}  // namespace covprop
