#pragma once
/// \file
/// Internal: the state of a LyapunovSolver, shared by the files of the dense Lyapunov/Stein
/// façade (solvers/src/lyapunov*.cpp; the file layout is in docs/solvers.md, "Implementation").

#include <chrono>
#include <complex>
#include <string>
#include <vector>

#include <Eigen/LU>

#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/block_triangular.hpp"
#include "covprop/solvers/internal/bartels_stewart.hpp"
#include "covprop/solvers/internal/matrix_ref.hpp"
#include "covprop/solvers/internal/number_text.hpp"
#include "covprop/solvers/internal/schur.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop {

namespace internal {

/// RelativeResidual with a caller-owned n x n workspace (kept by LyapunovSolver between solves).
double RelativeResidual(EquationKind kind, const Matrix& A, const ConstMatrixRef& Q,
                        const Matrix& P, const Matrix* E, Matrix* work);

namespace lyapunov {
using internal::Num;  // number_text.hpp
/// An eigenvalue in messages: "re" or "re+imi" (6 significant digits).
std::string ComplexString(std::complex<double> z);
}  // namespace lyapunov

}  // namespace internal

struct LyapunovSolver::Impl {
  using Clock = std::chrono::steady_clock;
  // Q is read where the caller keeps it (a Matrix or a mapped buffer): no copy on the
  // direct paths.
  using ConstMatrixRef = internal::ConstMatrixRef;

  EquationKind kind;
  LyapunovOptions options;
  Eigen::Index n = 0;
  bool computed = false;
  bool generalized = false;
  Matrix A;       // as given
  Matrix E;       // as given (generalized only)
  Eigen::PartialPivLU<Matrix> e_lu;
  Matrix ahat_generalized;  // E^{-1} A (generalized only)
  // The matrix whose Schur form is used: E^{-1} A, or A itself (no copy).
  const Matrix& Ahat() const { return generalized ? ahat_generalized : A; }
  // The one n x n workspace of a dense solve (PSD test, transformations, residual), kept
  // between solve() calls: fresh buffers cost first-touch page faults.
  Matrix work;
  // What the solve in progress knows about Q and P (set around the main SolveCore call only).
  internal::BartelsStewartHints bs_hints;
  bool have_schur_vectors = false;
  bool triangular_input = false;  // A already upper triangular: T = A, U = I
  internal::RealSchurForm schur;
  Status analysis_status = Status::kSuccess;
  LyapunovSummary analysis;  // filled by compute()
  double compute_seconds = 0.0;
  Status last_status = Status::kSuccess;
  LyapunovSummary summary;

  bool IsContinuous() const { return kind == EquationKind::kContinuous; }

  // What kAuto means for this A (chosen in Analyze: block-triangular when the structure pays).
  LyapunovMethod auto_method = LyapunovMethod::kBartelsStewart;
  // The block solver with its analysis of A (block Schur forms), when auto picks it.
  BlockTriangularSolver block_solver;
  bool have_block_solver = false;
  // Residual computed by the block solver (sparse A); invalid after a refinement correction.
  double block_residual = 0.0;
  bool block_residual_valid = false;

  LyapunovMethod Resolve(LyapunovMethod m) const {
    return m == LyapunovMethod::kAuto ? auto_method : m;
  }

  bool NeedsSchurVectors(LyapunovMethod m) const {
    m = Resolve(m);
    return m == LyapunovMethod::kBartelsStewart || m == LyapunovMethod::kHammarling;
  }

  // ---- analysis of A (lyapunov_analysis.cpp) ----
  // compute()'s work: the steps below, in order; a failed step sets analysis_status.
  void Analyze();
  // Generalized form: E's LU and E^{-1} A; false when E cannot be inverted.
  bool ReduceToStandardForm();
  // Block Schur forms (when the block method is used), or the dense Schur form; false on failure.
  bool ComputeSpectrum(bool use_blocks);
  // analysis.stable from the eigenvalues; returns the largest Re(l) (continuous) or |l|.
  double JudgeStability();
  // The uniqueness test on every eigenvalue pair; false (kNoUniqueSolution) when one is singular.
  bool TestUniqueness();
  bool EnsureSchurVectors(std::string* error);

  // ---- method choice (lyapunov_method_choice.cpp) ----
  // The auto rule for the block-triangular method (analyzes A's block structure when it may
  // pay); true when the block solver is to be used.
  bool ChooseBlockMethod();
  // What solveFactor() runs for options.method.
  LyapunovMethod FactorMethod() const;

  // ---- the dense solve paths (lyapunov_dense.cpp) ----
  Matrix TransformQ(const ConstMatrixRef& Q) const;  // E^{-1} Q E^{-T}
  Status SolveCore(LyapunovMethod method, const ConstMatrixRef& Qhat, bool symmetric, Matrix* P,
                        int* iterations, std::vector<std::string>* warnings,
                        std::string* message);

  // ---- accuracy of a solution (lyapunov_accuracy.cpp) ----
  void Refine(LyapunovMethod method, const ConstMatrixRef& Q, bool symmetric, Matrix* P);
  // The residual and (when asked for) the condition estimate of P, into summary.
  void AssessAccuracy(const ConstMatrixRef& Q, const Matrix& P);

  // ---- the solve (lyapunov.cpp) ----
  Status Fail(Status status, const std::string& message, LyapunovMethod method);
  Status Solve(const ConstMatrixRef& Q, Matrix* P, LyapunovMethod method);
  Status SolveFactor(const Matrix& B, Matrix* L);
  void Finish(const ConstMatrixRef& Q, const Matrix& P, Clock::time_point start);
};

}  // namespace covprop
