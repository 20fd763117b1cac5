/// \file
/// RADI shifts (docs/riccati.md, "Low-rank form: RADI"): Penzl's heuristic on the open-loop
/// pencil (A, E). The closed loop A - E K C_r differs from A by a rank-q term, so the Ritz values
/// of (A, E) cover its spectrum well; unstable ones are mirrored into the left half-plane.

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "covprop/solvers/internal/lr_adi_solver.hpp"  // Num
#include "low_rank_riccati_internal.hpp"

namespace covprop::internal::radi {

namespace {

using lr::Num;

// Arnoldi with two passes of classical Gram-Schmidt; the eigenvalues of the Hessenberg matrix.
template <typename Op>
std::vector<Complex> Ritz(const Op& op, Eigen::Index n, int steps) {
  steps = static_cast<int>(std::min<Eigen::Index>(steps, n));
  std::vector<Complex> out;
  if (steps <= 0) return out;
  Matrix V(n, steps + 1);
  Matrix H = Matrix::Zero(steps + 1, steps);
  V.col(0) = Vector::Ones(n) / std::sqrt(static_cast<double>(n));
  int k = 0;
  while (k < steps) {
    Vector w = op(V.col(k));
    if (!w.allFinite()) break;
    const double before = w.norm();
    for (int pass = 0; pass < 2; ++pass) {
      const Vector h = V.leftCols(k + 1).transpose() * w;
      w.noalias() -= V.leftCols(k + 1) * h;
      H.col(k).head(k + 1) += h;
    }
    const double beta = w.norm();
    H(k + 1, k) = beta;
    ++k;
    if (beta <= 1e-12 * std::max(before, 1e-300)) break;  // invariant subspace
    V.col(k) = w / beta;
  }
  if (k == 0) return out;
  Eigen::EigenSolver<Matrix> es(H.topLeftCorner(k, k), false);
  if (es.info() != Eigen::Success) return out;
  for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i) out.push_back(es.eigenvalues()(i));
  return out;
}

// |prod (t - s)/(t + conj s)| over the shifts, conjugates of complex ones included.
double Rational(Complex t, const std::vector<Complex>& shifts) {
  double v = 1.0;
  for (const Complex& s : shifts) {
    v *= std::abs(t - s) / std::abs(t + std::conj(s));
    if (s.imag() != 0.0) v *= std::abs(t - std::conj(s)) / std::abs(t + s);
  }
  return v;
}

// Penzl's min-max choice among the candidates (a complex one stands for its pair).
std::vector<Complex> Select(const std::vector<Complex>& cand, int count) {
  std::vector<Complex> chosen;
  double best = std::numeric_limits<double>::infinity();
  Complex first = cand[0];
  for (const Complex& s : cand) {
    double worst = 0.0;
    for (const Complex& t : cand) worst = std::max(worst, Rational(t, {s}));
    if (worst < best) best = worst, first = s;
  }
  chosen.push_back(first);
  int used = first.imag() != 0.0 ? 2 : 1;
  while (used < count) {
    double worst = -1.0;
    Complex next = cand[0];
    for (const Complex& t : cand) {
      const double v = Rational(t, chosen);
      if (v > worst) worst = v, next = t;
    }
    if (worst <= 0.0) break;  // every candidate is a shift already
    chosen.push_back(next);
    used += next.imag() != 0.0 ? 2 : 1;
  }
  return chosen;
}

}  // namespace

Status PenzlShifts(LrShiftedSystem* sys, const SparseMatrix& A, const SparseMatrix* E,
                   bool symmetric, const LowRankRiccatiOptions& opt, LowRankRiccatiSummary* s,
                   std::vector<Complex>* shifts) {
  const Eigen::Index n = A.rows();
  auto fail = [&](Status st, const std::string& why) {
    s->status = st;
    s->message = why;
    return st;
  };
  std::string msg;
  std::unique_ptr<LrFactor> fe, fa;
  if (E) {
    if (sys->Factor(0.0, 1.0, &fe, &msg) != Status::kSuccess)
      return fail(Status::kNumericalFailure, "E cannot be factorized: " + msg);
    ++s->factorizations;
  }
  auto op_plus = [&](const Vector& v) -> Vector {  // E^-1 A v
    Matrix w = A * v, x;
    if (!fe) return w.col(0);
    fe->Solve(w, &x);
    return x.col(0);
  };
  std::vector<Complex> ritz = Ritz(op_plus, n, opt.arnoldi_steps_plus);
  // A may be singular (an unstable or marginal model): then only the large Ritz values.
  if (opt.arnoldi_steps_minus > 0 && sys->Factor(1.0, 0.0, &fa, &msg) == Status::kSuccess) {
    ++s->factorizations;
    auto op_minus = [&](const Vector& v) -> Vector {  // A^-1 E v
      Matrix w = E ? Matrix(*E * v) : Matrix(v), x;
      fa->Solve(w, &x);
      return x.col(0);
    };
    for (const Complex& z : Ritz(op_minus, n, opt.arnoldi_steps_minus))
      if (z != 0.0) ritz.push_back(1.0 / z);
  } else if (opt.arnoldi_steps_minus > 0) {
    s->warnings.push_back("A cannot be factorized (" + msg +
                          "): shifts from the large Ritz values only");
  }
  std::vector<Complex> cand;
  bool mirrored = false;
  for (Complex z : ritz) {
    if (!std::isfinite(z.real()) || !std::isfinite(z.imag())) continue;
    if (symmetric || std::abs(z.imag()) <= 1e-10 * std::abs(z)) z = {z.real(), 0.0};
    s->ritz_values.push_back(z);
    if (z.real() >= 0.0) {
      // The closed loop has a mode near -conj(z), but the shift -conj(z) itself would make the
      // open-loop A + s E (which the solves factorize) singular: twice as far out keeps a
      // margin of Re z.
      mirrored = true;
      z = {-2.0 * z.real(), z.imag()};
      if (z.real() == 0.0) continue;
    }
    if (z.imag() < 0.0) z = std::conj(z);
    bool dup = false;
    for (const Complex& o : cand) dup = dup || std::abs(o - z) <= 1e-12 * std::abs(z);
    if (!dup) cand.push_back(z);
  }
  if (mirrored)
    s->warnings.push_back("(A, E) has Ritz values with Re >= 0 (A is not stable): they were "
                          "mirrored into shifts");
  if (cand.empty())
    return fail(Status::kNumericalFailure,
                "no usable shifts (Arnoldi found no Ritz value with Re != 0)");
  *shifts = Select(cand, opt.num_shifts);
  return Status::kSuccess;
}

}  // namespace covprop::internal::radi
