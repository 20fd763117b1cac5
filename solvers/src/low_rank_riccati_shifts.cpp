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

#include "covprop/solvers/internal/lr_adi_solver.hpp"  // Num
#include "covprop/solvers/internal/penzl_shifts.hpp"
#include "low_rank_riccati_internal.hpp"

namespace covprop::internal::radi {

using lr::Num;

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
  const Vector start = Vector::Ones(n);
  std::vector<Complex> ritz = penzl::ArnoldiRitz(op_plus, start, opt.arnoldi_steps_plus);
  // A may be singular (an unstable or marginal model): then only the large Ritz values.
  if (opt.arnoldi_steps_minus > 0 && sys->Factor(1.0, 0.0, &fa, &msg) == Status::kSuccess) {
    ++s->factorizations;
    auto op_minus = [&](const Vector& v) -> Vector {  // A^-1 E v
      Matrix w = E ? Matrix(*E * v) : Matrix(v), x;
      fa->Solve(w, &x);
      return x.col(0);
    };
    for (const Complex& z : penzl::ArnoldiRitz(op_minus, start, opt.arnoldi_steps_minus))
      if (z != 0.0) ritz.push_back(1.0 / z);
  } else if (opt.arnoldi_steps_minus > 0) {
    s->warnings.push_back("A cannot be factorized (" + msg +
                          "): shifts from the large Ritz values only");
  }
  std::vector<Complex> cand;
  bool mirrored = false;
  for (Complex z : ritz) {
    if (!std::isfinite(z.real()) || !std::isfinite(z.imag())) continue;
    z = penzl::Realified(z, symmetric);
    s->ritz_values.push_back(z);
    if (z.real() >= 0.0) {
      // The closed loop has a mode near -conj(z), but the shift -conj(z) itself would make the
      // open-loop A + s E (which the solves factorize) singular: twice as far out keeps a
      // margin of Re z.
      mirrored = true;
      z = {-2.0 * z.real(), z.imag()};
      if (z.real() == 0.0) continue;
    }
    penzl::AddCandidate(&cand, z);
  }
  if (mirrored)
    s->warnings.push_back("(A, E) has Ritz values with Re >= 0 (A is not stable): they were "
                          "mirrored into shifts");
  if (cand.empty())
    return fail(Status::kNumericalFailure,
                "no usable shifts (Arnoldi found no Ritz value with Re != 0)");
  *shifts = penzl::PenzlSelect(cand, opt.num_shifts);
  return Status::kSuccess;
}

}  // namespace covprop::internal::radi
