// The public dense Lyapunov/Stein façade: argument checks, compute() and solve(), and the solve
// itself (the block-triangular fast path, the PSD test of Q, the dispatch to a method, the
// summary). The other steps live in lyapunov_*.cpp (docs/solvers.md, "Implementation").
#include "covprop/solvers/lyapunov.hpp"
#include "covprop/core/error.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "covprop/core/internal/threads.hpp"
#include "covprop/core/internal/validation.hpp"
#include "covprop/solvers/block_triangular.hpp"
#include "covprop/solvers/internal/hammarling.hpp"
#include "covprop/solvers/internal/huge_pages.hpp"
#include "covprop/solvers/internal/lyapunov_impl.hpp"
#include "covprop/solvers/internal/psd_components.hpp"
#include "covprop/solvers/internal/schur.hpp"

namespace covprop {

using Eigen::Index;
using internal::lyapunov::Num;

// ---- solver --------------------------------------------------------------------------------

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

}  // namespace

Status LyapunovSolver::Impl::Fail(Status status, const std::string& message,
                                       LyapunovMethod method) {
  summary.status = status;
  summary.message = message;
  summary.is_covariance = false;
  summary.method = Resolve(method);
  last_status = status;
  return status;
}

void LyapunovSolver::Impl::Finish(const ConstMatrixRef& Q, const Matrix& P,
                                  Clock::time_point start) {
  AssessAccuracy(Q, P);
  summary.seconds = compute_seconds + Seconds(start);
}

Status LyapunovSolver::Impl::Solve(const ConstMatrixRef& Q, Matrix* P, LyapunovMethod method) {
  const auto start = Clock::now();
  summary = analysis;
  summary.method = Resolve(method);
  block_residual_valid = false;
  // Block-triangular: the block solver reads each input once (finiteness, symmetry, PSD test,
  // residual all from its nonzero lists), so none of the dense O(n^2) passes below are made;
  // at 609 states they cost four times the solve itself.
  // (The block method is only ever resolved with the block solver's analysis done.)
  if (analysis_status == Status::kSuccess &&
      summary.method == LyapunovMethod::kBlockTriangular && have_block_solver) {
    const LyapunovSummary bs = block_solver.solve(Q, P);
    // auto falls back to dense Bartels-Stewart where the block method does not apply.
    const bool fall_back = method == LyapunovMethod::kAuto &&
                           bs.status == Status::kNotApplicable && !bs.symmetric_q;
    if (!fall_back) {
      summary.symmetric_q = bs.symmetric_q;
      for (const std::string& w : bs.warnings)
        if (std::find(summary.warnings.begin(), summary.warnings.end(), w) ==
            summary.warnings.end())
          summary.warnings.push_back(w);
      if (bs.status != Status::kSuccess) {
        summary.seconds = compute_seconds + Seconds(start);
        return Fail(bs.status, bs.message, summary.method);
      }
      summary.is_covariance = bs.is_covariance;
      block_residual = bs.relative_residual;
      block_residual_valid = true;
      Refine(summary.method, Q, true, P);
      Finish(Q, *P, start);
      summary.status = Status::kSuccess;
      last_status = Status::kSuccess;
      return last_status;
    }
    summary.method = LyapunovMethod::kBartelsStewart;
  }
  RequireFinite(Q, "Q");
  if (analysis_status != Status::kSuccess) {
    last_status = analysis_status;
    summary.seconds = compute_seconds;
    return analysis_status;
  }
  const bool symmetric = IsExactlySymmetric(Q);
  summary.symmetric_q = symmetric;
  if (!symmetric) {
    summary.warnings.push_back("Q is not symmetric (relative asymmetry " +
                               Num((Q - Q.transpose()).norm() / internal::FrobeniusNorm(Q)) +
                               "): solved as given, P is not symmetric");
  }
  // PSD test: a Cholesky factorization (blocked, level 3) of Q + delta I with a rounding-level
  // shift succeeds iff Q has no eigenvalue below about -delta. Exactly singular PSD matrices
  // (G Q G^T of low rank, the common case) pass; an unpivoted LDL^T would be slower and its
  // info() flags zero pivots. Done per connected component of Q's graph (the same answer: Q is
  // block diagonal after a permutation), so a sparse Q costs no O(n^3).
  bool q_psd = false;
  bool q_factored = false;  // work holds R, R^T R = Q + delta I
  double delta = 0.0;
  if (symmetric) {
    // (Eigen's maxCoeff() asserts on an empty matrix: n = 0 is a valid, trivially PSD problem.)
    const double q_norm1 = n == 0 ? 0.0 : Q.cwiseAbs().colwise().sum().maxCoeff();
    delta = 64.0 * std::max<Index>(n, 1) * std::numeric_limits<double>::epsilon() * q_norm1;
    q_psd = n == 0 || internal::PsdByComponents(Q, delta, &work, &q_factored);
  }
  summary.is_covariance = summary.stable && symmetric && q_psd;
  if (symmetric && !q_psd)
    summary.warnings.push_back("Q is not positive semidefinite: P is not a covariance");

  Matrix qhat_storage;
  const ConstMatrixRef Qhat = generalized ? ConstMatrixRef(qhat_storage = TransformQ(Q)) : Q;
  std::string message;
  int iterations = 0;
  // The PSD test's Cholesky factor of Q makes the forward transformation cheaper; a covariance
  // solution makes the back-transformation cheaper (internal/bartels_stewart.hpp). Only for
  // this solve: refinement corrections are indefinite.
  bs_hints = {};
  if (q_factored && !generalized) {
    bs_hints.q_factor = &work;
    bs_hints.q_shift = delta;
  }
  bs_hints.solution_psd = summary.is_covariance;
  const Status st = SolveCore(summary.method, Qhat, symmetric, P, &iterations,
                                   &summary.warnings, &message);
  bs_hints = {};
  summary.iterations = iterations;
  if (st != Status::kSuccess) {
    summary.seconds = compute_seconds + Seconds(start);
    return Fail(st, message, summary.method);
  }
  if (!P->allFinite()) {
    summary.seconds = compute_seconds + Seconds(start);
    return Fail(Status::kNumericalFailure, "the solution has non-finite entries",
                summary.method);
  }
  Refine(summary.method, Q, symmetric, P);
  Finish(Q, *P, start);
  summary.status = Status::kSuccess;
  last_status = Status::kSuccess;
  return last_status;
}

Status LyapunovSolver::Impl::SolveFactor(const Matrix& B, Matrix* L) {
  const auto start = Clock::now();
  const Matrix Q = B * B.transpose();
  const LyapunovMethod method = FactorMethod();
  if (method == LyapunovMethod::kHammarling) {
    summary = analysis;
    summary.method = method;
    if (analysis_status != Status::kSuccess) {
      last_status = analysis_status;
      summary.seconds = compute_seconds;
      return analysis_status;
    }
    std::string error;
    if (!EnsureSchurVectors(&error))
      return Fail(Status::kNumericalFailure, "Schur decomposition failed: " + error, method);
    internal::RealSchurForm full = schur;
    if (triangular_input) full.U = Matrix::Identity(n, n);
    const Matrix Bhat = generalized ? Matrix(e_lu.solve(B)) : B;
    const bool ok = IsContinuous() ? internal::HammarlingContinuous(full, Bhat, L, &error)
                                   : internal::HammarlingDiscrete(full, Bhat, L, &error);
    if (!ok) return Fail(Status::kNotApplicable, error, method);
    summary.is_covariance = summary.stable;
    const Matrix P = (*L) * L->transpose();
    Finish(Q, P, start);
    summary.status = Status::kSuccess;
    return last_status = Status::kSuccess;
  }
  Matrix P;
  const Status st = Solve(Q, &P, method);
  if (st != Status::kSuccess) return st;
  if (n == 0) {  // (Eigen's eigensolver reads past an empty matrix)
    L->resize(0, 0);
    return Status::kSuccess;
  }
  // Factor P = L L^T from its eigendecomposition (P is PSD for stable problems).
  Eigen::SelfAdjointEigenSolver<Matrix> es(0.5 * (P + P.transpose()));
  const double dmax = n ? es.eigenvalues().cwiseAbs().maxCoeff() : 0.0;
  if (n && es.eigenvalues().minCoeff() < -64.0 * n * std::numeric_limits<double>::epsilon() * dmax)
    return Fail(Status::kNotApplicable,
                "P is not positive semidefinite (smallest eigenvalue " +
                    Num(es.eigenvalues().minCoeff()) + "): it has no real factor",
                method);
  *L = es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  summary.seconds = compute_seconds + Seconds(start);
  return Status::kSuccess;
}

LyapunovSolver::LyapunovSolver(EquationKind kind, LyapunovOptions options) {
  std::string error;
  if (!options.IsValid(&error)) throw InputError("LyapunovOptions: " + error);
  impl_ = std::make_unique<Impl>();
  impl_->kind = kind;
  impl_->options = options;
}

LyapunovSolver::~LyapunovSolver() = default;
LyapunovSolver::LyapunovSolver(LyapunovSolver&&) noexcept = default;
LyapunovSolver& LyapunovSolver::operator=(LyapunovSolver&&) noexcept = default;

LyapunovSolver::Impl& LyapunovSolver::impl() const {
  if (!impl_) throw std::logic_error("LyapunovSolver used after it was moved from");
  return *impl_;
}

LyapunovSolver& LyapunovSolver::compute(const Eigen::Ref<const Matrix>& A) {
  return Analyze(A, nullptr);
}

LyapunovSolver& LyapunovSolver::compute(const Eigen::Ref<const Matrix>& A,
                                        const Eigen::Ref<const Matrix>& E) {
  return Analyze(A, &E);
}

LyapunovSolver& LyapunovSolver::Analyze(const Eigen::Ref<const Matrix>& A,
                                        const Eigen::Ref<const Matrix>* E) {
  if (A.rows() != A.cols())
    throw InputError("A must be square (it is " + std::to_string(A.rows()) + " x " +
                                std::to_string(A.cols()) + ")");
  if (E && (E->rows() != A.rows() || E->cols() != A.cols()))
    throw InputError("E must have the size of A");
  if (E) RequireFinite(*E, "E");
  const auto start = Clock::now();
  impl().n = A.rows();
  internal::ResizeUninitialized(&impl().A, A.rows(), A.cols());  // huge-page hint, then copy
  // Copy (into the solver's own A: the workspace of the Schur form and the residual) and
  // finiteness check in one pass: each O(n^2) pass over A costs a quarter of the whole
  // block-triangular solve at 609 states. Non-finite = all exponent bits set: adding one
  // exponent unit then carries into the sign bit (integer OR, vectorized). Column by column:
  // A may be a view with an outer stride (contiguous for a Matrix or a Fortran-ordered buffer).
  {
    constexpr std::uint64_t kExponent = 0x7ff0000000000000ULL, kUnit = 0x0010000000000000ULL;
    const bool contiguous = A.outerStride() == A.rows();
    const Index runs = contiguous ? 1 : A.cols(), run = contiguous ? A.size() : A.rows();
    std::uint64_t bad = 0;
    for (Index c = 0; c < runs; ++c) {
      const double* src = A.data() + c * A.outerStride();
      double* dst = impl().A.data() + c * A.rows();
      for (Index k = 0; k < run; ++k) {
        dst[k] = src[k];
        bad |= (std::bit_cast<std::uint64_t>(src[k]) & kExponent) + kUnit;
      }
    }
    if (bad >> 63) RequireFinite(impl().A, "A");  // throws, naming the first bad entry
  }
  if (E) impl().E = *E;
  else impl().E.resize(0, 0);
  impl().generalized = E != nullptr;
  internal::WithThreads(impl().options.num_threads, [&] { impl().Analyze(); });
  impl().computed = true;
  impl().compute_seconds = Seconds(start);
  impl().analysis.seconds = impl().compute_seconds;
  impl().summary = impl().analysis;
  impl().last_status = impl().analysis_status;
  return *this;
}

Status LyapunovSolver::solve(const Eigen::Ref<const Matrix>& Q, Matrix* P) {
  if (!impl().computed) throw std::logic_error("LyapunovSolver::solve before compute");
  if (Q.rows() != impl().n || Q.cols() != impl().n)
    throw InputError("Q must be " + std::to_string(impl().n) + " x " +
                                std::to_string(impl().n));
  // (Q's finiteness is checked in Impl::Solve: by the block solver from its nonzeros, or densely.)
  Status status = Status::kSuccess;
  internal::WithThreads(impl().options.num_threads, [&] {
    if (P->data() == Q.data() && Q.size() > 0) {  // the solution would overwrite Q, which the
                                                  // refinement and the residual still read
      const Matrix q = Q;
      status = impl().Solve(q, P, impl().options.method);
    } else {
      status = impl().Solve(Q, P, impl().options.method);
    }
  });
  return status;
}

Status LyapunovSolver::solveFactor(const Matrix& B, Matrix* L) {
  if (!impl().computed) throw std::logic_error("LyapunovSolver::solveFactor before compute");
  if (B.rows() != impl().n)
    throw InputError("B must have " + std::to_string(impl().n) + " rows");
  RequireFinite(B, "B");
  Status status = Status::kSuccess;
  internal::WithThreads(impl().options.num_threads,
                        [&] { status = impl().SolveFactor(B, L); });
  return status;
}

Status LyapunovSolver::info() const { return impl().last_status; }
const LyapunovSummary& LyapunovSolver::summary() const { return impl().summary; }
const LyapunovOptions& LyapunovSolver::options() const { return impl().options; }

LyapunovSummary SolveLyapunov(EquationKind kind, const Eigen::Ref<const Matrix>& A,
                              const Eigen::Ref<const Matrix>& Q, Matrix* P,
                              const LyapunovOptions& options, const Matrix* E) {
  LyapunovSolver solver(kind, options);
  if (E) solver.compute(A, *E);
  else solver.compute(A);
  solver.solve(Q, P);
  return solver.summary();
}

}  // namespace covprop
