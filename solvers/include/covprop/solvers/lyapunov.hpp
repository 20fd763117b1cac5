#pragma once
/// \file
/// Dense steady-state covariance: continuous and discrete Lyapunov equations.
///
/// Continuous: \f$F P + P F^T + Q = 0\f$, generalized \f$A P E^T + E P A^T + Q = 0\f$.
/// Discrete (Stein): \f$P = A P A^T + Q\f$, generalized \f$A P A^T - E P E^T + Q = 0\f$.
/// The math, stopping rules and method choice are in docs/solvers.md.

#include <complex>
#include <memory>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"

namespace covprop {

/// Which equation: continuous-time Lyapunov or discrete-time Stein.
enum class EquationKind { kContinuous, kDiscrete };

/// The dense methods. Every one is selectable by name (ToString/FromString).
enum class LyapunovMethod {
  kAuto,            ///< pick from size, kind and structure
  kBartelsStewart,  ///< real Schur form, recursive blocked quasi-triangular solve
  kHammarling,      ///< Cholesky factor of P directly from Q = B B^T (Q must be PSD)
  kSmith,           ///< fixed-point iteration P <- A P A^T + Q (continuous: after a Cayley transform)
  kDoubling,        ///< squared Smith: A <- A^2, Q <- Q + A Q A^T (continuous: after a Cayley transform)
  kSign,            ///< Newton iteration for the matrix sign function (stable continuous only)
  /// BTF permutation to block upper triangular form, block back-substitution with small
  /// Sylvester / Stein-Sylvester solves (block_triangular.hpp); symmetric Q, no E.
  kBlockTriangular,
};

const char* ToString(EquationKind kind);
const char* ToString(LyapunovMethod method);
/// Parses "continuous"/"discrete"; false on anything else.
bool FromString(const std::string& text, EquationKind* kind);
/// Parses a method name as printed by ToString ("auto", "bartels-stewart", "hammarling",
/// "smith", "doubling", "sign", "block-triangular"); false on anything else.
bool FromString(const std::string& text, LyapunovMethod* method);
/// All method names, for help texts.
std::vector<std::string> LyapunovMethodNames();

/// Options of a dense Lyapunov/Stein solve. Defaults are what `covprop lyap` uses.
struct LyapunovOptions {
  LyapunovMethod method = LyapunovMethod::kAuto;

  /// Iterative methods stop when the relative change ||P_{k+1} - P_k||_F / ||P_{k+1}||_F falls
  /// below this (Smith, doubling) or ||Z_k + I||_1 does (sign function).
  double tolerance = 1e-15;
  /// Hard cap on iterations of any iterative method (never an endless loop).
  int max_iterations = 100;
  /// Smith (not doubling) may need many more steps than doubling; its own cap.
  int max_smith_iterations = 100000;
  /// Shift p > 0 of the Cayley transform (continuous Smith/doubling); 0 picks one automatically.
  double cayley_shift = 0.0;

  /// Iterative refinement with residuals in double-double arithmetic, corrections from the same
  /// factorization. -1: automatic (on for n <= refinement_auto_limit), 0: off, k > 0: at most k
  /// steps.
  int refinement_steps = -1;
  /// Largest n for which automatic refinement is on (its residual costs O(n^3) double-double).
  int refinement_auto_limit = 400;

  /// Compute LyapunovSummary::relative_residual (the docs/conventions.md residual of the returned
  /// P on
  /// the original equation): one n x n product with A (continuous) or about 1.6 (discrete), a
  /// few percent of a dense solve. false: the residual is NaN; for callers that solve in a loop
  /// and check P another way. Refinement computes its own residual either way.
  bool compute_residual = true;

  /// Estimate the condition (sep) with a 1-norm estimator: a few extra triangular solves.
  /// -1: automatic (on for n <= condition_auto_limit), 0: off, 1: on.
  int estimate_condition = -1;
  int condition_auto_limit = 500;

  /// Relative tolerance of the uniqueness test: a pair is singular when
  /// |l_i + l_j| <= tau * max(|l_i|, |l_j|) (continuous) or |1 - l_i l_j| <= tau * max(1, |l_i
  /// l_j|)
  /// (discrete). 0 means the default 64 n eps.
  double singularity_tolerance = 0.0;

  /// Threads for the solver's parallel parts (the double-double residual of the refinement,
  /// the block-triangular solve): 0 all cores (TBB's default), 1 serial, k at most k [0].
  int num_threads = 0;

  /// True when the options are consistent; otherwise false and a one-line reason.
  bool IsValid(std::string* error) const;
};

/// What a solve did and how good the result is.
struct LyapunovSummary {
  EquationKind kind = EquationKind::kContinuous;
  LyapunovMethod method = LyapunovMethod::kAuto;  ///< the method actually used (never kAuto)
  Status status = Status::kSuccess;
  std::string message;  ///< one line; why a solve failed
  int n = 0;
  bool generalized = false;   ///< an E matrix was given
  bool symmetric_q = true;    ///< Q was symmetric (P then symmetric by construction)
  bool stable = true;         ///< continuous: Re l < 0; discrete: |l| < 1 (for the pencil with E)
  bool is_covariance = false;  ///< solved, stable, Q symmetric PSD: P is a steady-state covariance
  double relative_residual = 0.0;  ///< as defined in docs/conventions.md (on the original equation)
  int iterations = 0;              ///< iterative methods; 0 for direct ones
  int refinement_steps = 0;        ///< refinement corrections applied
  double seconds = 0.0;            ///< solve time (without file input/output)
  /// Estimate of sep = 1 / ||L^{-1}||_1 for the Lyapunov operator L(X) = F X + X F^T (or
  /// A X A^T - X) in the Schur basis (what SLICOT calls SEP); NaN when not estimated.
  double sep_estimate = std::numeric_limits<double>::quiet_NaN();
  /// sep / ||L||_1: an estimate of the reciprocal condition number of L (1 = perfectly
  /// conditioned); NaN when not estimated.
  double rcond_estimate = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::string> warnings;
  /// With kNoUniqueSolution: the offending pairs (l_i, l_j).
  std::vector<std::pair<std::complex<double>, std::complex<double>>> offending_eigenvalues;
  /// Eigenvalues of F (or of the pencil (A, E)).
  ComplexVector eigenvalues;

  /// One line: method, status, residual, time.
  std::string BriefReport() const;
  /// Several lines: everything above, warnings included.
  std::string FullReport() const;
};

/// Dense Lyapunov/Stein solver. Factorizes A (and E) once in compute(); solve() may then be
/// called for several right-hand sides. Follows Eigen's compute()/info() pattern:
///
///     covprop::LyapunovSolver solver(covprop::EquationKind::kContinuous);
///     solver.compute(F);
///     covprop::Matrix P;
///     if (solver.solve(Q, &P) != covprop::Status::kSuccess) { ... solver.summary() ... }
///
/// Dimension mismatches, non-finite entries and invalid options throw covprop::InputError.
class LyapunovSolver {
 public:
  explicit LyapunovSolver(EquationKind kind, LyapunovOptions options = {});
  ~LyapunovSolver();
  LyapunovSolver(LyapunovSolver&&) noexcept;
  LyapunovSolver& operator=(LyapunovSolver&&) noexcept;

  /// Analyzes A: Schur form where the method needs it, eigenvalues, stability, uniqueness.
  /// The inputs are `Eigen::Ref`s, so a Matrix or a column-major map of foreign memory (a NumPy
  /// buffer) binds without a copy; the solver keeps its own copy of A (and E) as the
  /// workspace of the Schur form and of the residual.
  LyapunovSolver& compute(const Eigen::Ref<const Matrix>& A);
  /// Generalized form with E (E must be nonsingular).
  LyapunovSolver& compute(const Eigen::Ref<const Matrix>& A, const Eigen::Ref<const Matrix>& E);

  /// Solves for P with right-hand side Q (any square Q; a non-symmetric Q gives a warning and
  /// a non-symmetric P). Q is read where it lies (Bartels-Stewart and block-triangular; the
  /// iterative methods and the refinement take one copy, docs/solvers.md). P may alias Q (Q is
  /// then copied once: the residual needs it).
  Status solve(const Eigen::Ref<const Matrix>& Q, Matrix* P);
  /// Solves for a factor with Q = B B^T: on success P = L L^T with L n x n (lower triangular
  /// from Hammarling, which auto uses for stable problems; other methods factor their P when it
  /// is positive semidefinite, and report kNotApplicable when it is not).
  Status solveFactor(const Matrix& B, Matrix* L);

  /// Status of the last compute() or solve().
  Status info() const;
  /// Summary of the last solve (or of compute() when it failed).
  const LyapunovSummary& summary() const;
  const LyapunovOptions& options() const;

 private:
  LyapunovSolver& Analyze(const Eigen::Ref<const Matrix>& A, const Eigen::Ref<const Matrix>* E);

  struct Impl;
  Impl& impl() const;  ///< throws std::logic_error on a moved-from solver
  std::unique_ptr<Impl> impl_;
};

/// One-shot convenience: continuous or discrete, optional E (nullptr for none). A and Q bind
/// without a copy as in LyapunovSolver.
LyapunovSummary SolveLyapunov(EquationKind kind, const Eigen::Ref<const Matrix>& A,
                              const Eigen::Ref<const Matrix>& Q, Matrix* P,
                              const LyapunovOptions& options = {}, const Matrix* E = nullptr);

/// Relative residual of docs/conventions.md for a candidate P (E may be nullptr), in double
/// precision.
double RelativeResidual(EquationKind kind, const Matrix& A, const Matrix& Q, const Matrix& P,
                        const Matrix* E = nullptr);

}  // namespace covprop
