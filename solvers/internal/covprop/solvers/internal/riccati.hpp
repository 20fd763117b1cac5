#pragma once
/// \file
/// The pieces of the dense Riccati solver shared by its translation units (riccati*.cpp):
/// the problem in standard form and the methods on it. Internal: use SolveRiccati.
/// The mathematics is in docs/riccati.md.

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <limits>
#include <string>
#include <vector>

#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/riccati.hpp"

namespace covprop::internal {

/// The equation in the filter convention with E removed (E^{-1} applied from the left, and
/// E^{-T} from the right to Q):
///   continuous: As P + P As^T - (P C^T + Ss) R^{-1} (P C^T + Ss)^T + Qs = 0,
///   discrete:   P = As P As^T - (As P C^T + Ss)(C P C^T + R)^{-1}(As P C^T + Ss)^T + Qs,
/// and, when R is positive definite, without the cross term: At = As - Ss R^{-1} C,
/// Qt = Qs - Ss R^{-1} Ss^T, G = C^T R^{-1} C.
struct RiccatiProblem {
  bool continuous = true;
  Eigen::Index n = 0, p = 0;
  // The original data (not owned); S and E may be null.
  const Matrix* A = nullptr;
  const Matrix* C = nullptr;
  const Matrix* Q = nullptr;  // exactly symmetric
  const Matrix* R = nullptr;  // exactly symmetric
  const Matrix* S = nullptr;
  const Matrix* E = nullptr;
  // Standard form.
  Matrix As, Qs, Ss;  // Ss is n x p (zero without S)
  bool has_s = false;
  Eigen::PartialPivLU<Matrix> e_lu;  // of E (generalized only)
  // R positive definite (always for continuous problems) and its Cholesky factor.
  bool r_definite = false;
  Eigen::LLT<Matrix> r_llt;
  Matrix At, Qt, G;  // r_definite only
  /// Size of the balanced Hamiltonian, sqrt(||At||_F^2 + ||G||_F ||Qt||_F) (or from As, Qs), for
  /// absolute tolerances; 1 when that is 0.
  double scale = 1.0;
  bool generalized() const { return E != nullptr; }
  /// M <- E^{-1} M E^{-T} (no-op without E): maps an original residual to the standard form.
  void MapToStandard(Matrix* M) const;
};

/// The state scaling D = diag(2^k_i) of docs/riccati.md#scaling for a built problem: the
/// methods then solve the problem of Pt = D^-1 P D^-1 (A D^-1 A D, C D, Q D^-1 Q D^-1, S D^-1 S,
/// E D^-1 E D; exact). Per state, a symplectic balancing of the Hamiltonian (applied when its
/// exponents spread over 2^16 or more); uniformly, d^2 the power of 4 nearest to a scalar model's
/// ||P|| (applied beyond about 2^-39 .. 2^39). Empty (D = I) for a well-scaled problem or
/// without G (singular R). O(n^2) per balancing sweep.
std::vector<int> StateScalingExponents(const RiccatiProblem& problem);

/// What one method reports back to the dispatcher.
struct MethodResult {
  Status status = Status::kSuccess;
  std::string message;
  int iterations = 0;
  std::vector<std::string> warnings;
};

/// Structure-preserving doubling (needs r_definite). P = the converged H_k. H_0 = Qt +
/// regularization I: from H_0 = Qt the iterates are those of the Riccati recursion from P = 0,
/// which misses the stabilizing solution when an unstable mode is not driven by the noise
/// (H stays 0 on it); a small regularization and Newton refinement on the original equation
/// find it.
MethodResult SolveDoubling(const RiccatiProblem& problem, const RiccatiOptions& options,
                           double tolerance, Matrix* P, double regularization = 0.0);
/// The regularization of a doubling restart: 1e-8 of the size of Qt (or of the problem).
double DoublingRegularization(const RiccatiProblem& problem);
/// True when the closed loop of P is stable (its eigenvalues, no Schur vectors).
bool IsStabilizing(const RiccatiProblem& problem, const Matrix& P);
/// Ordered generalized Schur form of the extended pencil (dgges with a selection function).
/// kNoUniqueSolution when the pencil does not have n stable eigenvalues.
MethodResult SolveSchur(const RiccatiProblem& problem, Matrix* P);
/// Newton-Kleinman / Hewer with line search, from P = 0 when the open loop without cross term
/// is stable, otherwise from a loose doubling (or schur) solution.
MethodResult SolveNewton(const RiccatiProblem& problem, const RiccatiOptions& options,
                         Matrix* P);

/// The closed loop of a candidate P in standard form: K (n x p) and Ac = As - K C. Returns false
/// when C P C^T + R (discrete) is not positive definite (K, Ac are then from an LU solve).
bool ClosedLoop(const RiccatiProblem& problem, const Matrix& P, Matrix* K, Matrix* Ac);
/// The residual of the standard-form equation in double (exactly symmetric), with the
/// Frobenius norms of its terms summed in *term_norms (optional).
Matrix StandardResidual(const RiccatiProblem& problem, const Matrix& P, const Matrix& K,
                        double* term_norms = nullptr);
/// The residual of the original equation in double-double, rounded (exactly symmetric), with
/// the Frobenius norms of its terms summed in *term_norms (optional).
Matrix ExtendedResidual(const RiccatiProblem& problem, const Matrix& P,
                        double* term_norms = nullptr);
/// ||residual||_F of the original equation in double and the sum of its terms' norms (the
/// contract residual of docs/conventions.md is their quotient).
void ContractResidual(bool continuous, const Matrix& A, const Matrix& C, const Matrix& Q,
                      const Matrix& R, const Matrix& P, const Matrix* S, const Matrix* E,
                      double* numerator, double* denominator);

/// One Newton correction loop on P (exactly symmetric on return).
struct NewtonLoop {
  int max_steps = 3;
  double tolerance = 0.0;   ///< stop once ||t N||_F <= tolerance ||P||_F (0: never on this)
  bool line_search = false;
  bool extended = false;    ///< residual of the original equation in double-double
  bool refinement = true;   ///< stop (and undo the last step) as soon as the residual grows
  bool estimate_condition = false;  ///< sep of each correction's closed-loop operator
};
struct NewtonOutcome {
  Status status = Status::kSuccess;
  std::string message;
  int steps = 0;
  bool converged = false;
  /// ||residual||_F of the returned P in standard form, and the Frobenius norms of its terms
  /// (of the original equation for the extended residual).
  double residual_norm = 0.0;
  double term_norms = 0.0;
  /// When the last correction was undone (the usual end of a refinement at the rounding
  /// level), the returned P's closed loop Ac was the operator of that correction: from its
  /// Schur form, the eigenvalues and, with estimate_condition, sep and sep / ||Omega||_1.
  bool have_closed_loop = false;
  ComplexVector closed_loop_eigenvalues;
  double sep = std::numeric_limits<double>::quiet_NaN();
  double rcond = std::numeric_limits<double>::quiet_NaN();
};
NewtonOutcome RunNewton(const RiccatiProblem& problem, const NewtonLoop& loop, Matrix* P);

/// Modes of the open loop with no stabilizing solution: unstable or boundary modes that C does
/// not see, boundary modes that the noise does not drive. Empty when none is found.
std::vector<RiccatiMode> DiagnoseModes(const RiccatiProblem& problem);

/// "0.5", "-1+2i", for messages.
std::string FormatEigenvalue(std::complex<double> z);

}  // namespace covprop::internal
