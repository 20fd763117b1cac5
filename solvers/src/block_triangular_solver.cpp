// BlockTriangularSolver (analysis of A kept, then solves) and SolveLyapunovBlockTriangular.
// docs/block-triangular.md ("Full solve", "One analysis of A").
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>

#include "covprop/core/error.hpp"
#include "covprop/core/internal/validation.hpp"
#include "covprop/solvers/block_triangular.hpp"
#include "covprop/solvers/internal/block_triangular_structure.hpp"
#include "covprop/solvers/internal/block_triangular_substitution.hpp"
#include "covprop/solvers/internal/psd_components.hpp"

namespace covprop {

using Eigen::Index;

namespace {

using Clock = std::chrono::steady_clock;

std::string Num(double v, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string ComplexString(std::complex<double> z) {
  if (z.imag() == 0.0) return Num(z.real(), 6);
  return Num(z.real(), 6) + (z.imag() < 0 ? "-" : "+") + Num(std::abs(z.imag()), 6) + "i";
}

}  // namespace

struct BlockTriangularSolver::Impl {
  EquationKind kind = EquationKind::kContinuous;
  BlockTriangularOptions options;
  bool computed = false;
  bool scanned = false;  // a_nz and S describe the last A
  int n = 0;
  // The core refers to a_nz and structure: both live here, at fixed addresses.
  internal::Nonzeros a_nz;
  BlockStructure structure;
  Eigen::SparseMatrix<double> S;  // A on its pattern (residual when the block one cannot)
  std::unique_ptr<internal::BlockBackSubstitution> core;
  LyapunovSummary analysis;
  internal::Nonzeros q_nz;  // reused between solves
  void Scan(const Matrix& A);
};

BlockTriangularSolver::BlockTriangularSolver() : impl_(std::make_unique<Impl>()) {}
BlockTriangularSolver::~BlockTriangularSolver() = default;
BlockTriangularSolver::BlockTriangularSolver(BlockTriangularSolver&&) noexcept = default;
BlockTriangularSolver& BlockTriangularSolver::operator=(BlockTriangularSolver&&) noexcept =
    default;

const LyapunovSummary& BlockTriangularSolver::analysis() const { return impl_->analysis; }

// One scan of A: the nonzeros give the finiteness check, the structure and the blocks.
void BlockTriangularSolver::Impl::Scan(const Matrix& A) {
  internal::RequireSquare(A);
  computed = false;
  scanned = false;
  core.reset();
  n = static_cast<int>(A.rows());
  internal::ScanNonzeros(A, &a_nz);
  internal::RequireFiniteNonzeros(a_nz, "A");
  S = internal::SparseOf(A, a_nz.pattern);
  scanned = true;
}

const BlockStructure& BlockTriangularSolver::analyzePattern(const Matrix& A,
                                                            double* estimated_flops) {
  Impl& m = *impl_;
  m.Scan(A);
  m.structure = internal::StructureFromPattern(m.a_nz.pattern);
  if (estimated_flops)
    *estimated_flops = internal::EstimateFlopsFromPattern(m.structure, m.a_nz.pattern);
  return m.structure;
}

const LyapunovSummary& BlockTriangularSolver::compute(EquationKind kind, const Matrix& A,
                                                      const BlockTriangularOptions& options,
                                                      const BlockStructure* structure) {
  Impl& m = *impl_;
  internal::RequireValid(options);
  m.Scan(A);
  const int n = m.n;
  if (structure) {
    if (structure->n != n || static_cast<int>(structure->permutation.size()) != n ||
        static_cast<int>(structure->block_of_state.size()) != n ||
        structure->block_start.empty() || structure->block_start.front() != 0 ||
        structure->block_start.back() != n)
      throw InputError("block structure does not belong to A (size mismatch)");
    m.structure = *structure;
  } else {
    m.structure = internal::StructureFromPattern(m.a_nz.pattern);
  }
  return factorize(kind, options);
}

const LyapunovSummary& BlockTriangularSolver::factorize(EquationKind kind,
                                                        const BlockTriangularOptions& options_in) {
  const auto start = Clock::now();
  Impl& m = *impl_;
  if (!m.scanned) throw std::logic_error("BlockTriangularSolver::factorize before analyzePattern");
  internal::RequireValid(options_in);
  m.options = options_in;
  m.computed = false;
  m.core.reset();
  m.kind = kind;
  const int n = m.n;
  const bool continuous = kind == EquationKind::kContinuous;
  LyapunovSummary& sum = m.analysis;
  sum = LyapunovSummary{};
  sum.kind = kind;
  sum.method = LyapunovMethod::kBlockTriangular;
  sum.n = n;
  sum.generalized = false;
  sum.is_covariance = false;  // only a successful solve makes P a covariance
  auto finish = [&](Status st, const std::string& msg) -> const LyapunovSummary& {
    sum.status = st;
    sum.message = msg;
    sum.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    m.computed = true;
    return sum;
  };
  m.core = std::make_unique<internal::BlockBackSubstitution>(kind, m.a_nz, m.structure);
  std::string error;
  if (!m.core->Analyze(&error)) return finish(Status::kNumericalFailure, error);
  sum.eigenvalues = m.core->eigenvalues();
  const auto& lambda = sum.eigenvalues;
  bool stable = true;
  double worst = continuous ? -std::numeric_limits<double>::infinity() : 0.0;
  for (Index i = 0; i < n; ++i) {
    const double v = continuous ? lambda(i).real() : std::abs(lambda(i));
    worst = std::max(worst, v);
    if (continuous ? !(v < 0.0) : !(v < 1.0)) stable = false;
  }
  sum.stable = stable;
  // Uniqueness on every eigenvalue pair, exactly the dense solver's test (a structurally zero
  // block of P with a singular pair would make the solution non-unique too).
  const double tau = internal::PairTolerance(m.options, n);
  Vector abs_l = lambda.cwiseAbs(), re_l = lambda.real();
  std::size_t found = 0;
  // O(n) proof that no pair is singular for clearly stable spectra: continuous, every
  // |Re l_i| > tau |l_i| with Re l_i < 0 gives |Re l_i + Re l_j| > tau max(|l_i|, |l_j|);
  // discrete, max |l|^2 < 1 - tau gives |1 - l_i l_j| > tau.
  bool all_regular = n > 0;
  if (continuous) {
    for (Index i = 0; i < n && all_regular; ++i)
      all_regular = re_l(i) < 0.0 && -re_l(i) > tau * abs_l(i);
  } else {
    const double mx = n ? abs_l.maxCoeff() : 0.0;
    all_regular = mx * mx < 1.0 - tau;
  }
  for (Index i = 0; i < n && !all_regular; ++i)
    for (Index j = i; j < n; ++j) {
      if (continuous) {
        if (std::abs(re_l(i) + re_l(j)) > tau * std::max(abs_l(i), abs_l(j))) continue;
      } else {
        const double prod = abs_l(i) * abs_l(j);
        if (std::abs(1.0 - prod) > tau * std::max(1.0, prod)) continue;
      }
      const std::complex<double> a = lambda(i), b = lambda(j);
      const bool singular =
          continuous ? std::abs(a + b) <= tau * std::max(std::abs(a), std::abs(b))
                     : std::abs(1.0 - a * b) <= tau * std::max(1.0, std::abs(a * b));
      if (singular) {
        ++found;
        if (sum.offending_eigenvalues.size() < 8) sum.offending_eigenvalues.emplace_back(a, b);
      }
    }
  if (found > 0) {
    const auto& [a, b] = sum.offending_eigenvalues.front();
    std::string msg = "eigenvalues " + ComplexString(a) + " and " + ComplexString(b) +
                      (continuous ? " give l_i + l_j = 0" : " give l_i l_j = 1");
    if (found > 1) msg += " (" + std::to_string(found) + " such pairs)";
    return finish(Status::kNoUniqueSolution, msg);
  }
  if (!stable)
    sum.warnings.push_back(
        std::string(continuous ? "F is not stable (max Re(l) = " : "A is not stable (max |l| = ") +
        Num(worst, 6) + "): P solves the equation but is not a steady-state covariance");
  return finish(Status::kSuccess, "");
}

LyapunovSummary BlockTriangularSolver::solve(const Eigen::Ref<const Matrix>& Q, Matrix* P) {
  Impl& m = *impl_;
  if (!m.computed) throw std::logic_error("BlockTriangularSolver::solve before compute");
  if (!P) throw InputError("P must not be null");
  const auto start = Clock::now();
  if (Q.rows() != m.n || Q.cols() != m.n)
    throw InputError("Q must be " + std::to_string(m.n) + " x " + std::to_string(m.n) +
                     " (it is " + SizeText(Q) + ")");
  // One scan of Q: finiteness, symmetry, the pattern of P, the PSD test.
  internal::ScanNonzeros(Q, &m.q_nz);
  internal::RequireFiniteNonzeros(m.q_nz, "Q");
  LyapunovSummary sum = m.analysis;
  sum.is_covariance = false;
  auto finish = [&](Status st, const std::string& msg) {
    sum.status = st;
    sum.message = msg;
    if (st != Status::kSuccess) sum.is_covariance = false;
    sum.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    return sum;
  };
  sum.symmetric_q = internal::IsSymmetricFromNonzeros(Q, m.q_nz);
  if (m.analysis.status != Status::kSuccess) return finish(m.analysis.status, m.analysis.message);
  if (!sum.symmetric_q)
    return finish(Status::kNotApplicable, "the block-triangular method needs a symmetric Q");
  std::string error;
  if (!m.core->Solve(Q, m.q_nz, P, &error)) return finish(Status::kNumericalFailure, error);
  sum.relative_residual = std::numeric_limits<double>::quiet_NaN();
  if (m.options.compute_residual && !m.core->Residual(Q, m.q_nz, &sum.relative_residual))
    sum.relative_residual = internal::SparseResidual(m.kind, m.S, Q, *P);
  // Covariance: stable and Q PSD (a rounding-level shifted Cholesky, as the dense solver).
  bool q_psd = true;
  if (sum.stable && m.n > 0) {
    Matrix work;
    q_psd = internal::PsdByComponents(Q, -1.0, &work, nullptr, &m.q_nz.pattern);
    if (!q_psd) sum.warnings.push_back("Q is not positive semidefinite: P is not a covariance");
  }
  sum.is_covariance = sum.stable && q_psd;
  return finish(Status::kSuccess, "");
}

LyapunovSummary SolveLyapunovBlockTriangular(EquationKind kind, const Matrix& A,
                                             const Matrix& Q, Matrix* P,
                                             const BlockTriangularOptions& options,
                                             const BlockStructure* structure) {
  const auto start = Clock::now();
  internal::RequireSquare(A);
  if (Q.rows() != A.rows() || Q.cols() != A.cols())
    throw InputError("Q must be " + std::to_string(A.rows()) + " x " +
                     std::to_string(A.rows()) + " (it is " + SizeText(Q) + ")");
  BlockTriangularSolver solver;
  const LyapunovSummary& analysis = solver.compute(kind, A, options, structure);
  LyapunovSummary sum;
  if (analysis.status != Status::kSuccess) {
    sum = analysis;
    // Q is still checked: a non-finite Q is an input error and a non-symmetric one not
    // applicable, whatever A is.
    RequireFinite(Q, "Q");
    sum.symmetric_q = IsExactlySymmetric(Q);
    if (!sum.symmetric_q) {
      sum.status = Status::kNotApplicable;
      sum.message = "the block-triangular method needs a symmetric Q";
    }
  } else {
    sum = solver.solve(Q, P);
  }
  sum.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return sum;
}

}  // namespace covprop
