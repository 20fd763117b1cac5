#pragma once
/// \file
/// Large sparse continuous filter Riccati equations with low-rank data: RADI.
///
/// The descriptor-form filter equation (`docs/riccati.md#descriptor-form`, S = 0)
/// \f[ A P E^T + E P A^T - E P C^T R^{-1} C P E^T + B B^T = 0, \qquad P \approx Z Z^T, \f]
/// for few measurements (C: q x n) and Q = B B^T of low rank, solved by the RADI iteration
/// (Benner, Bujanović, Kürschner & Saak 2018) in filter form with residual factor W:
/// \f[ W_0 = B,\quad V = (A - E K C_r + \sigma E)^{-1} W,\quad G = C_r V,\quad
///     I + G^T G = L L^T,\quad F = \sqrt{-2\,\mathrm{Re}\,\sigma}\; V L^{-T}, \f]
/// \f[ Z \leftarrow [Z,\ F],\quad K \leftarrow K + F (C_r F)^T,\quad
///     W \leftarrow W + \sqrt{-2\,\mathrm{Re}\,\sigma}\; E F L^{-1}, \f]
/// with \f$C_r = L_R^{-1} C\f$ (\f$R = L_R L_R^T\f$), \f$K = P C_r^T\f$; the residual is
/// exactly \f$W W^T\f$. The derivation, shifts, stopping and cost are in docs/riccati.md
/// ("Low-rank form: RADI").

#include <complex>
#include <limits>
#include <string>
#include <vector>

#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/low_rank.hpp"  // SparseMatrix
#include "covprop/solvers/lyapunov.hpp"  // EquationKind

namespace covprop {

/// Options of SolveLowRankRiccati. Defaults are what `covprop riccati continuous ... --b`
/// uses.
struct LowRankRiccatiOptions {
  /// Stop when ||W^T W||_F / ||B^T B||_F <= tolerance (the residual over ||Q||_F: stricter than
  /// the contract relative residual, whose denominator also holds 2 ||A P E^T||_F).
  double tolerance = 1e-10;
  /// Iteration cap (one real shift or one member of a complex pair is one iteration). An
  /// equation without a stabilizing solution ends here with kNotConverged.
  int max_iterations = 300;
  /// Shifts given by the caller (Re < 0), cycled instead of computed ones; a complex shift
  /// stands for the pair (s, conj s). Empty (default): Penzl's heuristic on (A, E).
  std::vector<std::complex<double>> shifts;
  /// Penzl: number of shifts chosen (a complex pair counts as two), Arnoldi steps with E^-1 A
  /// (largest Ritz values) and with A^-1 E (smallest).
  int num_shifts = 10;
  int arnoldi_steps_plus = 40;
  int arnoldi_steps_minus = 25;
  /// Compress Z once at the end (eigen-decomposition of Z^T Z, smallest directions dropped
  /// while a bound on the residual change stays within compression_fraction * tolerance).
  bool compress = true;
  double compression_fraction = 0.1;
  /// Compute the exact residual of the result at the end (QR of [A Z, E Z, B]: O(n r^2));
  /// otherwise the summary reports the RADI value ||W^T W||_F.
  bool exact_residual = true;
  /// Use CHOLMOD when A and E are symmetric and A + s E is definite; else UMFPACK.
  bool allow_cholesky = true;
  /// Two-sided symmetry test of A and E: ||M - M^T||_max <= symmetry_tolerance * ||M||_max.
  double symmetry_tolerance = 1e-14;

  /// True when the options are consistent; otherwise false and a one-line reason naming the
  /// field.
  bool IsValid(std::string* error) const;
};

/// What a low-rank Riccati solve did.
struct LowRankRiccatiSummary {
  /// kSuccess; kNotConverged (the cap was reached: slow convergence, or no stabilizing
  /// solution); kSingular (A + s E singular for a shift and a perturbed one);
  /// kNumericalFailure (non-finite values, a failed factorization, unbounded growth of the
  /// residual, no usable shifts); kCancelled (the process-wide cancellation flag);
  /// kOutOfMemory. No stabilizing solution cannot be proven here: it ends as kNotConverged or
  /// kNumericalFailure (the dense SolveRiccati names the modes).
  Status status = Status::kSuccess;
  std::string message;  ///< one line: why it failed; empty on success
  int n = 0;
  int m = 0;  ///< columns of B
  int p = 0;  ///< measurements (rows of C)
  bool generalized = false;
  bool symmetric = false;     ///< A and E symmetric
  std::string factorization;  ///< "cholmod", "umfpack" or "cholmod+umfpack"
  int iterations = 0;
  int rank = 0;  ///< columns of the returned Z
  int columns_before_compression = 0;
  int factorizations = 0;  ///< numeric factorizations of A + s E (and of A, E for the shifts)
  /// ||W^T W||_F / ||B^T B||_F after each iteration.
  std::vector<double> residual_history;
  /// Shifts in the order used (the conjugate of a complex shift follows it implicitly).
  std::vector<std::complex<double>> shifts;
  /// Ritz values of (A, E) found by the shift computation.
  std::vector<std::complex<double>> ritz_values;
  /// `docs/conventions.md#riccati-equations` for P = Z Z^T: ||residual||_F / (2 ||A P E^T||_F +
  /// ||E P C^T R^-1 C P E^T||_F + ||B B^T||_F), every norm in low-rank form.
  double relative_residual = std::numeric_limits<double>::quiet_NaN();
  /// ||residual||_F / ||B^T B||_F (the stopping measure, for the returned Z).
  double rhs_relative_residual = std::numeric_limits<double>::quiet_NaN();
  bool exact_residual = false;  ///< the two residuals were computed from Z (else from W)
  /// Timings (seconds): shifts, RADI loop (factorizations and solves included), the
  /// factorizations alone, compression, residual, total.
  double seconds_shifts = 0.0;
  double seconds_iteration = 0.0;
  double seconds_factorization = 0.0;
  double seconds_compression = 0.0;
  double seconds_residual = 0.0;
  double seconds = 0.0;
  std::vector<std::string> warnings;

  /// One line: status, rank, iterations, residual, time.
  std::string BriefReport() const;
  /// Several lines: everything above.
  std::string FullReport() const;
};

/// Solves the continuous filter Riccati equation above for a real Z (n x rank), P ~ Z Z^T.
/// A: n x n sparse, B: n x m, C: q x n, R: q x q symmetric positive definite, E (nullptr: E = I)
/// n x n sparse nonsingular. `kind` must be continuous: discrete throws InputError ("low-rank
/// form: continuous only"). Throws InputError on mismatched sizes, non-finite entries, an R that
/// is not symmetric positive definite, a null Z or invalid options; every other outcome is a
/// status (Z is then empty).
LowRankRiccatiSummary SolveLowRankRiccati(EquationKind kind, const SparseMatrix& A,
                                          const Matrix& B, const Matrix& C, const Matrix& R,
                                          Matrix* Z, const LowRankRiccatiOptions& options = {},
                                          const SparseMatrix* E = nullptr);

/// Norms of the continuous filter Riccati residual of P = Z Z^T, without n x n matrices
/// (QR of [A Z, E Z, B]; E nullptr: E = I).
struct LowRankRiccatiResidual {
  double residual = 0.0;  ///< ||A P E^T + E P A^T - E P C^T R^-1 C P E^T + B B^T||_F
  double lyapunov_term = 0.0;  ///< ||A P E^T||_F
  double gain_term = 0.0;      ///< ||E P C^T R^-1 C P E^T||_F
  double q_term = 0.0;         ///< ||B B^T||_F
  /// residual / (2 lyapunov_term + gain_term + q_term) (`docs/conventions.md#riccati-equations`).
  double Relative() const;
};
/// InputError on mismatched sizes or an R that is not symmetric positive definite.
LowRankRiccatiResidual LowRankRiccatiResidualNorms(const SparseMatrix& A, const Matrix& B,
                                                   const Matrix& C, const Matrix& R,
                                                   const Matrix& Z,
                                                   const SparseMatrix* E = nullptr);

}  // namespace covprop
