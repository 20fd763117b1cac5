#pragma once
/// \file
/// Large sparse Lyapunov equations with low-rank right-hand side: the low-rank ADI method.
///
/// Continuous (generalized when E is given, E = I otherwise):
/// \f[ A X E^T + E X A^T + B B^T = 0, \qquad X \approx Z Z^T, \f]
/// discrete: \f$ A X A^T - E X E^T + B B^T = 0 \f$ (Stein, \f$X = A X A^T + B B^T\f$ for E = I),
/// solved through the Cayley transform \f$ A_c = A - E,\ E_c = A + E,\ B_c = \sqrt2 B \f$, which
/// maps it to the continuous form with the same solution.
///
/// The G-LR-ADI iteration (Penzl; Li & White; Benner, Kürschner & Saak) with residual factor W:
/// \f[ W_0 = B,\quad V_k = (A + p_k E)^{-1} W_{k-1},
///     W_k = W_{k-1} - 2\,\mathrm{Re}(p_k)\,E V_k,
///     \quad Z_k = [Z_{k-1},\ \sqrt{-2\,\mathrm{Re}\,p_k}\, V_k], \f]
/// so that the residual is exactly \f$ R_k = W_k W_k^T \f$ and \f$\|R_k\|_F = \|W_k^T W_k\|_F\f$
/// costs O(n m^2). A complex pair \f$(p, \bar p)\f$ is handled with one complex solve and real
/// arithmetic otherwise (Benner, Kürschner & Saak 2013), so Z stays real.
/// The math, shift strategies and defaults are in docs/low-rank-adi.md.

#include <complex>
#include <string>
#include <vector>

#include <Eigen/SparseCore>

#include "covprop/core/cancel.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop {

/// Compressed-column sparse matrix as read by ReadMatrixMarketSparse.
using SparseMatrix = Eigen::SparseMatrix<double>;

/// How ADI shifts are chosen.
enum class ShiftStrategy {
  kPenzl,       ///< Penzl's heuristic: Arnoldi Ritz values of E^-1 A and A^-1 E, min-max choice
  kProjection,  ///< self-generating: Ritz values of the pencil projected on the latest ADI block
};

const char* ToString(ShiftStrategy strategy);
/// Parses "penzl" / "projection"; false on anything else.
bool FromString(const std::string& text, ShiftStrategy* strategy);

/// Options of SolveLowRankLyapunov. Defaults are what `covprop lyap --b ... --method lr-adi`
/// uses.
struct LowRankOptions {
  /// Stop when the residual measure below is <= tolerance.
  double tolerance = 1e-10;
  /// false (default): the usual LR-ADI measure ||R||_F / ||B^T B||_F = ||W^T W||_F / ||B^T B||_F.
  /// true: the contract relative residual ||R||_F / (2 ||A||_F ||E||_F ||X||_F + ||B B^T||_F)
  /// (docs/conventions.md; discrete: (||A||_F^2 + ||E||_F^2) ||X||_F + ||B B^T||_F), with ||E||_F
  /// taken as 1 when E = I, as the dense solvers do. The contract measure is much looser on
  /// stiff problems (rail 20209: contract 1e-10 is ||R|| / ||B^T B|| ~ 1e-3), so the default
  /// stops on the stricter one; the contract residual of the result is always reported and is
  /// then far below the tolerance.
  bool contract_residual = false;
  /// Iteration cap (one real shift or one member of a complex pair is one iteration).
  int max_iterations = 500;
  ShiftStrategy shift_strategy = ShiftStrategy::kPenzl;
  /// Shifts given by the caller (Re < 0), cycled instead of computed ones; a complex shift
  /// stands for the pair (p, conj p). Empty (default): shift_strategy decides.
  std::vector<std::complex<double>> shifts;
  /// Penzl: number of shifts chosen (a complex pair counts as two). 10: on the rail models
  /// 10 shifts need about as many ADI steps as 16 with 6 fewer factorizations (the step
  /// counts are in docs/low-rank-adi.md).
  int num_shifts = 10;
  /// Penzl: Arnoldi steps with E^-1 A (largest Ritz values) and with A^-1 E (smallest).
  int arnoldi_steps_plus = 40;
  int arnoldi_steps_minus = 25;
  /// Projection: at most this many trailing columns of Z span the projection space.
  int projection_columns = 0;  ///< 0: 2 m (two ADI blocks)
  /// Keep the factorization of each distinct shift while it is cycled (Penzl); memory
  /// O(num_shifts nnz(L)). Off: refactor every time.
  bool cache_factorizations = true;
  /// Compress Z once at the end: eigen-decomposition of Z^T Z = V diag(l) V^T, drop the
  /// smallest directions while the bound ||Delta R||_F <= 2 ||A||_2 ||E||_2 ||Delta X||_F
  /// (discrete (||A||_2^2 + ||E||_2^2) ||Delta X||_F; ||.||_2 bounded by
  /// min(||.||_F, sqrt(||.||_1 ||.||_inf))) keeps the stopping measure within
  /// max(compression_fraction * tolerance, (tolerance - ADI residual) / 2) of the ADI residual,
  /// so it stays below tolerance; Z <- Z V_r (orthogonal columns).
  bool compress = true;
  double compression_fraction = 0.1;
  /// Compute the exact residual ||A Z Z^T E^T + E Z Z^T A^T + B B^T||_F at the end (QR of
  /// [A Z, E Z, B]: O(n r^2)); otherwise the summary reports the ADI estimate ||W^T W||_F.
  bool exact_residual = true;
  /// With exact_residual, for a continuous equation iterated with real shifts only (symmetric
  /// pencils): evaluate it by the ADI identity R(Z Z^T) = W W^T - (A D (E D)^T + E D (A D)^T)
  /// (W the last ADI residual factor, D the directions compression dropped; from the Gram
  /// matrix of the narrower [W, A D, E D], whose terms are of the residual's size) when that
  /// takes fewer flops, and keep it only when 16 Gaussian probes of the returned Z confirm it
  /// to 5 % of max(residual, tolerance level) (else the QR of [A Z, E Z, B]). False: always
  /// the QR. `docs/low-rank-adi.md#exact-residual`.
  bool residual_identity = true;
  /// Use CHOLMOD when A and E are symmetric and the shifted matrix is definite; else UMFPACK.
  bool allow_cholesky = true;
  /// Two-sided symmetry test: ||M - M^T||_max <= symmetry_tolerance * ||M||_max.
  double symmetry_tolerance = 1e-14;
  /// Per-call cancellation (core/cancel.hpp): a cancelled token (or the process-wide request)
  /// is seen before each ADI iteration and ends the solve with Status::kCancelled (no factor;
  /// the summary has the iterations and residual history done so far).
  CancellationToken cancel;

  /// True when the options are consistent; otherwise false and a one-line reason.
  bool IsValid(std::string* error) const;
};

/// What a low-rank solve did.
struct LowRankSummary {
  EquationKind kind = EquationKind::kContinuous;
  Status status = Status::kSuccess;
  std::string message;  ///< one line: why it failed
  int n = 0;
  int m = 0;               ///< columns of B
  bool generalized = false;
  bool symmetric = false;  ///< A and E symmetric (CHOLMOD path possible, real Ritz values)
  std::string factorization;  ///< "cholmod", "umfpack" or "cholmod+umfpack"
  int iterations = 0;
  int rank = 0;               ///< columns of the returned Z
  int columns_before_compression = 0;
  int factorizations = 0;     ///< numeric factorizations of A + p E
  /// The convergence measure (options.contract_residual decides which) after each iteration.
  std::vector<double> residual_history;
  /// Shifts in the order used (the conjugate of a complex shift follows it implicitly).
  std::vector<std::complex<double>> shifts;
  /// Contract relative residual of the returned Z (exact with options.exact_residual; else the
  /// ADI estimate).
  double relative_residual = 0.0;
  /// ||R||_F / ||B^T B||_F of the returned Z (same source as relative_residual).
  double rhs_relative_residual = 0.0;
  bool exact_residual = false;  ///< the two residuals above were computed exactly
  /// ... by the ADI identity R(Z Z^T) = W W^T - (A D (E D)^T + E D (A D)^T) (D the dropped
  /// directions; Gaussian probes of the returned Z confirmed it to 2 %) rather than the QR of
  /// [A Z, E Z, B] (`docs/low-rank-adi.md#exact-residual`).
  bool residual_by_identity = false;
  /// Ritz values found by the shift computation (for failure messages).
  std::vector<std::complex<double>> ritz_values;
  /// Timings (seconds): shift computation, ADI loop (factorizations and solves included),
  /// factorizations alone, compression, exact residual, total.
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

/// Solves the continuous or discrete equation above for a real factor Z (n x rank) with
/// X ~ Z Z^T. `E` may be nullptr (E = I). Throws covprop::InputError on mismatched sizes,
/// non-square A, non-finite entries or invalid options; every other failure is a status.
LowRankSummary SolveLowRankLyapunov(EquationKind kind, const SparseMatrix& A, const Matrix& B,
                                    Matrix* Z, const LowRankOptions& options = {},
                                    const SparseMatrix* E = nullptr);

/// Exact Frobenius norm of the residual of X = Z Z^T without forming an n x n matrix:
/// continuous R = A Z Z^T E^T + E Z Z^T A^T + B B^T, discrete R = A Z Z^T A^T - E Z Z^T E^T +
/// B B^T, written as R = U M U^T with U = [A Z, E Z, B]; with U = Q T (Householder QR),
/// ||R||_F = ||T M T^T||_F. `E` may be nullptr (E = I).
double LowRankResidualNorm(EquationKind kind, const SparseMatrix& A, const Matrix& B,
                           const Matrix& Z, const SparseMatrix* E = nullptr);

/// The contract relative residual (docs/conventions.md) of X = Z Z^T from the norm above:
/// continuous ||R||_F / (2 ||A||_F ||E||_F ||Z^T Z||_F + ||B^T B||_F), discrete
/// ||R||_F / ((||A||_F^2 + ||E||_F^2) ||Z^T Z||_F + ||B^T B||_F); ||E||_F = 1 for E = I.
double LowRankRelativeResidual(EquationKind kind, const SparseMatrix& A, const Matrix& B,
                               const Matrix& Z, const SparseMatrix* E = nullptr);

}  // namespace covprop
