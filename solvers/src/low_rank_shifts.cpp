/// \file
/// ADI shifts (docs/low-rank-adi.md): Penzl's heuristic (Arnoldi Ritz values of E^-1 A and
/// A^-1 E, min-max selection; Wachspress's shifts over the Ritz range for a symmetric pencil)
/// and the self-generating projection shifts, with the stability
/// check on the Ritz values. The Ritz values and the selection are shared with RADI
/// (internal/penzl_shifts.hpp, low_rank_ritz.cpp).

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "covprop/solvers/internal/lr_adi_solver.hpp"
#include "covprop/solvers/internal/penzl_shifts.hpp"

namespace covprop::internal::lr {

using penzl::ArnoldiRitz;
using penzl::PenzlSelect;
using penzl::ProjectedRitz;

namespace {

// Relative change of the largest |Ritz value| per Arnoldi step below which a run on a
// symmetric pencil stops (two steps in a row; docs/low-rank-adi.md#shifts).
constexpr double kArnoldiSettle = 1e-3;

/// Normalizes Ritz values into shift candidates: tiny imaginary parts dropped (all of them for a
/// symmetric pencil), one of each conjugate pair kept (Im > 0), duplicates removed.
std::vector<Complex> Candidates(const std::vector<Complex>& ritz, bool symmetric) {
  std::vector<Complex> out;
  for (const Complex& z : ritz) penzl::AddCandidate(&out, penzl::Realified(z, symmetric));
  return out;
}

}  // namespace

Status AdiSolver::InitialShifts(std::vector<Complex>* shifts) {
  if (UserShifts()) {
    for (Complex p : opt_.shifts) shifts->push_back(p.imag() < 0 ? std::conj(p) : p);
  } else if (opt_.shift_strategy == ShiftStrategy::kPenzl) {
    if (PenzlShifts(shifts) != Status::kSuccess) return s_.status;
  } else {
    if (ProjectionShifts(B_, true, shifts) != Status::kSuccess) return s_.status;
  }
  return Status::kSuccess;
}

Status AdiSolver::CheckStable(const std::vector<Complex>& ritz) {
  for (const Complex& mu : ritz) {
    if (mu.real() >= 0.0) {
      const Complex l = Original(mu);
      return Fail(Status::kUnstable,
                  "the pencil is not stable: Ritz value " + Num(l) +
                      (kind_ == EquationKind::kContinuous ? " has Re >= 0"
                                                          : " has modulus >= 1") +
                      "; low-rank ADI needs a stable (A, E) (use a dense method)");
    }
  }
  return Status::kSuccess;
}

Status AdiSolver::PenzlShifts(std::vector<Complex>* shifts) {
  const Eigen::Index n = A_.rows();
  std::string msg;
  std::unique_ptr<LrFactor> fe, fa;
  if (has_e_) {
    const Status st = sys_->Factor(0.0, 1.0, &fe, &msg);
    if (st != Status::kSuccess)
      return Fail(st == Status::kSingular ? Status::kSingular
                                                  : Status::kNumericalFailure,
                  std::string(kind_ == EquationKind::kContinuous ? "E" : "A + E (Cayley)") +
                      " cannot be factorized: " + msg);
  }
  const Status st = sys_->Factor(1.0, 0.0, &fa, &msg);
  if (st != Status::kSuccess)
    return Fail(st == Status::kSingular ? Status::kNoUniqueSolution
                                                : Status::kNumericalFailure,
                kind_ == EquationKind::kContinuous
                    ? "A is singular (eigenvalue 0, so l_i + l_j = 0): " + msg
                    : "A - E is singular (eigenvalue 1, so l_i l_j = 1): " + msg);
  s_.factorizations += has_e_ ? 2 : 1;
  const Vector start = Vector::Ones(n);
  auto op_plus = [&](const Vector& v) -> Vector {  // E^-1 A v
    Matrix w = A_ * v, x;
    if (!fe) return w.col(0);
    fe->Solve(w, &x);
    return x.col(0);
  };
  auto op_minus = [&](const Vector& v) -> Vector {  // A^-1 E v
    Matrix w = has_e_ ? Matrix(E_ * v) : Matrix(v), x;
    fa->Solve(w, &x);
    return x.col(0);
  };
  // A symmetric pencil gets Wachspress's shifts, which need only the two ends of the Ritz
  // range: each run stops once its largest |Ritz value| has settled (kArnoldiSettle).
  const double settle = s_.symmetric ? kArnoldiSettle : 0.0;
  std::vector<Complex> ritz = ArnoldiRitz(op_plus, start, opt_.arnoldi_steps_plus, settle);
  for (const Complex& z : ArnoldiRitz(op_minus, start, opt_.arnoldi_steps_minus, settle))
    if (z != 0.0) ritz.push_back(1.0 / z);
  for (Complex& z : ritz)
    if (s_.symmetric) z = {z.real(), 0.0};
  for (const Complex& z : ritz) s_.ritz_values.push_back(Original(z));
  if (ritz.empty())
    return Fail(Status::kNumericalFailure, "Arnoldi produced no Ritz values");
  if (CheckStable(ritz) != Status::kSuccess) return s_.status;
  if (s_.symmetric) {
    // A real spectrum: Wachspress's min-max shifts over the whole Ritz range [-b, -a]. The
    // Arnoldi Ritz values cluster at the two ends, so Penzl's choice among them leaves the
    // interior of the spectrum barely damped (rail 20209: 56 ADI steps and 392 columns with
    // these 10 shifts, 59 and 413 with Penzl's).
    double a = std::numeric_limits<double>::infinity(), b = 0.0;
    for (const Complex& z : ritz) {
      a = std::min(a, -z.real());
      b = std::max(b, -z.real());
    }
    shifts->clear();
    for (double p : penzl::WachspressShifts(a, b, opt_.num_shifts)) shifts->push_back(p);
    if (!shifts->empty()) return Status::kSuccess;
  }
  *shifts = PenzlSelect(Candidates(ritz, s_.symmetric), opt_.num_shifts);
  return Status::kSuccess;
}

Status AdiSolver::ProjectionShifts(const Matrix& Y, bool initial,
                                          std::vector<Complex>* shifts) {
  std::vector<Complex> ritz = ProjectedRitz(A_, has_e_ ? &E_ : nullptr, Y);
  shifts->clear();
  bool mirrored = false;
  for (Complex z : ritz) {
    if (s_.symmetric) z = {z.real(), 0.0};
    if (z.real() >= 0.0) {
      // Ritz values of a symmetric pencil lie in its spectrum: a right-half-plane one proves
      // instability. Otherwise it may be a projection artefact: mirror it.
      if (s_.symmetric || initial) {
        s_.ritz_values.push_back(Original(z));
        return CheckStable({z});
      }
      z = {-z.real(), z.imag()};
      if (z.real() == 0.0) continue;
      mirrored = true;
    }
    shifts->push_back(z);
  }
  if (mirrored && s_.warnings.size() < 8)
    s_.warnings.push_back("projection produced Ritz values with Re >= 0; they were mirrored");
  *shifts = Candidates(*shifts, s_.symmetric);
  if (shifts->empty())
    return Fail(Status::kNumericalFailure, "projection produced no usable shifts");
  // Large-modulus shifts first (Kürschner's ordering is not critical for convergence).
  std::sort(shifts->begin(), shifts->end(),
            [](const Complex& a, const Complex& b) { return std::abs(a) > std::abs(b); });
  return Status::kSuccess;
}

Status AdiSolver::RefreshProjectionShifts(const ChunkedFactor& Z, Loop* loop) {
  const Eigen::Index n = A0_.rows(), m = B0_.cols();
  const Eigen::Index q = opt_.projection_columns > 0
                             ? opt_.projection_columns
                             : std::max<Eigen::Index>(Z.cols - loop->cycle_start_cols, m);
  loop->cycle_start_cols = Z.cols;
  const auto ts = Clock::now();
  std::vector<Complex> fresh;
  // The latest ADI columns and the residual factor W: the directions ADI has not yet
  // damped, whose Ritz values are the shifts wanted next.
  Matrix Y(n, std::min(q, Z.cols) + m);
  Y.leftCols(Y.cols() - m) = Z.Trailing(q);
  Y.rightCols(m) = loop->W;
  if (ProjectionShifts(Y, false, &fresh) != Status::kSuccess) return s_.status;
  s_.seconds_shifts += Since(ts);
  loop->shifts = fresh;
  loop->cache.clear();
  loop->cache.resize(loop->shifts.size());
  loop->cache_used.assign(loop->shifts.size(), Complex());
  return Status::kSuccess;
}

}  // namespace covprop::internal::lr
