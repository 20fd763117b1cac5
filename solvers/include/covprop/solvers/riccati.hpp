#pragma once
/// \file
/// Steady-state Kalman filter covariance: continuous and discrete algebraic Riccati equations.
///
/// Discrete (predicted, a priori):
/// \f$P = A P A^T - (A P C^T + S)(C P C^T + R)^{-1}(A P C^T + S)^T + Q\f$;
/// continuous: \f$F P + P F^T - (P C^T + S) R^{-1} (P C^T + S)^T + Q = 0\f$; with an optional E
/// (descriptor form \f$E \dot x = A x + w\f$, \f$E x_{k+1} = A x_k + w_k\f$). The solution
/// returned is
/// the stabilizing one (A - K C stable). Equations and residual:
/// `docs/conventions.md#riccati-equations`;
/// methods, the generalized form and the failure diagnosis: docs/riccati.md.

#include <complex>
#include <limits>
#include <string>
#include <vector>

#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/lyapunov.hpp"  // EquationKind

namespace covprop {

/// The dense Riccati methods. Every one is selectable by name (ToString/FromString).
enum class RiccatiMethod {
  kAuto,      ///< doubling, falling back to schur where doubling does not apply or fails
  kDoubling,  ///< structure-preserving doubling (SDA; continuous after a Cayley transform)
  kNewton,    ///< Newton-Kleinman (continuous) / Hewer (discrete) with line search
  kSchur,     ///< ordered generalized Schur form of the extended pencil (LAPACK dgges)
};

const char* ToString(RiccatiMethod method);
/// Parses "auto", "doubling", "newton", "schur"; false (and *method unchanged) otherwise.
bool FromString(const std::string& text, RiccatiMethod* method);
/// All method names, for help texts.
std::vector<std::string> RiccatiMethodNames();

/// Options of a dense Riccati solve. Defaults are what `covprop riccati` uses.
struct RiccatiOptions {
  RiccatiMethod method = RiccatiMethod::kAuto;
  /// Doubling and Newton stop when the relative change ||P_{k+1} - P_k||_F / ||P_{k+1}||_F is
  /// at most this (refinement then takes the residual to the rounding level).
  double tolerance = 1e-13;
  /// Hard cap on doubling or Newton iterations.
  int max_iterations = 100;
  /// Newton: exact line search (continuous) or residual-decrease backtracking (discrete).
  bool line_search = true;
  /// Newton correction steps after any method: -1 automatic (at most 3, while the residual
  /// decreases), 0 off, k > 0 at most k.
  int refinement_steps = -1;
  /// The refinement residual is computed in double-double (core/extended_precision.hpp) for
  /// n <= this, in double above (its cost is O(n^3) double-double operations).
  int extended_residual_limit = 400;
  /// Condition estimate and forward-error bound: -1 automatic (n <= condition_auto_limit), 0
  /// off, 1 on. A few closed-loop Lyapunov solves in the Schur basis.
  int estimate_condition = -1;
  int condition_auto_limit = 400;
  /// Scale the state by a diagonal D of powers of 2, P = D Pt D, before any method when the
  /// problem is badly scaled (state scales spread over 2^16, or a scalar model's ||P|| beyond
  /// about 1e+-12); exact, undone on return, and the residual, rcond and error bound are the
  /// original problem's. A well-scaled problem is solved unchanged. `docs/riccati.md#scaling`.
  bool balance = true;
  /// 0 = TBB's default (all cores), 1 = serial, k > 1 = at most k threads (the
  /// double-double residual; BLAS threads are OpenBLAS's own). Results never depend on it.
  int num_threads = 0;

  /// True when the options are consistent; otherwise false and a one-line reason.
  bool IsValid(std::string* error) const;
};

/// A mode (eigenvalue of the open-loop A, after the cross-covariance transformation) that
/// prevents a stabilizing solution.
struct RiccatiMode {
  std::complex<double> eigenvalue;
  bool undetectable = false;  ///< unstable or on the boundary, and the measurements do not see it
  bool undriven = false;      ///< on the boundary, and the process noise does not drive it
};

/// What a Riccati solve did and how good the result is.
struct RiccatiSummary {
  EquationKind kind = EquationKind::kContinuous;
  RiccatiMethod method = RiccatiMethod::kAuto;  ///< the method that produced P (never kAuto)
  /// kSuccess, kNoUniqueSolution (no stabilizing solution: see modes), kNotConverged,
  /// kNotPositiveDefinite (discrete: C P C^T + R not positive definite at the solution),
  /// kNumericalFailure (E singular, a LAPACK failure, a breakdown, a computed P that is not
  /// stabilizing while no mode rules a stabilizing solution out), kCancelled.
  Status status = Status::kSuccess;
  std::string message;  ///< one line; why a solve failed
  int n = 0;            ///< states
  int p = 0;            ///< measurements (rows of C)
  bool generalized = false;        ///< an E matrix was given
  bool cross_covariance = false;   ///< an S matrix was given
  /// `docs/conventions.md#riccati-equations`; its numerator in double-double when the refinement
  /// computed one (extended_residual), else in double.
  double relative_residual = std::numeric_limits<double>::quiet_NaN();
  int iterations = 0;        ///< doubling or Newton iterations (0 for schur)
  int refinement_steps = 0;  ///< Newton corrections applied after the method
  bool extended_residual = false;  ///< the refinement (and relative_residual) used double-double
  double seconds = 0.0;
  /// sep(Omega) / ||Omega||_1 for the closed-loop Lyapunov operator Omega(X) = A_c X + X A_c^T
  /// (discrete A_c X A_c^T - X), estimated in its Schur basis; NaN when not estimated.
  double rcond_estimate = std::numeric_limits<double>::quiet_NaN();
  /// First-order estimate of ||P - P_exact||_F / ||P||_F from the residual, its rounding error
  /// and sep(Omega); NaN when not estimated.
  double forward_error_bound = std::numeric_limits<double>::quiet_NaN();
  /// Eigenvalues of the closed loop A - K C (of the pencil (A - E K C, E) with E).
  ComplexVector closed_loop_eigenvalues;
  double spectral_abscissa = std::numeric_limits<double>::quiet_NaN();  ///< max Re of those
  double spectral_radius = std::numeric_limits<double>::quiet_NaN();    ///< max |.| of those
  /// With kNoUniqueSolution: the modes that have no stabilizing solution (empty when the
  /// diagnosis found none to name).
  std::vector<RiccatiMode> modes;
  std::vector<std::string> warnings;

  /// One line: method, status, residual, time.
  std::string BriefReport() const;
  /// Several lines: everything above, warnings included.
  std::string FullReport() const;
};

/// Solves the Riccati equation of `kind` for the stabilizing P (n x n, exactly symmetric).
/// A, Q: n x n; C: p x n; R: p x p; S (optional): n x p; E (optional, nonsingular): n x n.
///
/// Bad input throws covprop::InputError: a size mismatch, a non-finite entry, invalid options,
/// Q or R not symmetric, R not positive definite (continuous) or not positive semidefinite
/// (discrete; a singular R is solved by the schur method). Numerical outcomes are the summary's
/// status; on failure P holds the last iterate (or is empty) and is no stabilizing solution.
RiccatiSummary SolveRiccati(EquationKind kind, const Matrix& A, const Matrix& C, const Matrix& Q,
                            const Matrix& R, Matrix* P, const RiccatiOptions& options = {},
                            const Matrix* S = nullptr, const Matrix* E = nullptr);

/// The filter gain for a solution P: continuous \f$K = (P C^T + E^{-1} S) R^{-1}\f$, discrete
/// \f$K = E^{-1}(A P C^T + S)(C P C^T + R)^{-1}\f$ (E = I when nullptr): the gain of the state
/// estimate, so that A - K C (E^{-1}A - K C) is the closed loop. Bad input: InputError.
Matrix RiccatiGain(EquationKind kind, const Matrix& A, const Matrix& C, const Matrix& R,
                   const Matrix& P, const Matrix* S = nullptr, const Matrix* E = nullptr);

/// The filtered (a posteriori) covariance \f$P^+ = P - P C^T (C P C^T + R)^{-1} C P\f$ of a
/// discrete predicted P, exactly symmetric. InputError on a size mismatch or when C P C^T + R
/// is not positive definite.
Matrix FilteredCovariance(const Matrix& C, const Matrix& R, const Matrix& P);

/// Relative residual of `docs/conventions.md#riccati-equations` for a candidate P (S, E may be
/// nullptr), in double precision.
double RiccatiRelativeResidual(EquationKind kind, const Matrix& A, const Matrix& C,
                               const Matrix& Q, const Matrix& R, const Matrix& P,
                               const Matrix* S = nullptr, const Matrix* E = nullptr);

}  // namespace covprop
