// Newton's method on the Riccati equation (Kleinman continuous, Hewer discrete), on covprop's
// own Lyapunov/Stein kernels (the real Schur form and Bartels-Stewart of LyapunovSolver): with
// the closed loop Ac = As - K C of the iterate P, the correction N solves
// Ac N + N Ac^T + Res(P) = 0 (discrete: Ac N Ac^T - N + Res(P) = 0). The same loop refines the
// result of any method. docs/riccati.md#newton.
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>

#include "covprop/core/cancel.hpp"
#include "covprop/solvers/internal/bartels_stewart.hpp"
#include "covprop/solvers/internal/condition.hpp"
#include "covprop/solvers/internal/riccati.hpp"
#include "covprop/solvers/internal/schur.hpp"
#include "covprop/core/internal/symmetric.hpp"

namespace covprop::internal {

using Eigen::Index;

namespace {


// Exact line search of Benner and Byers for the continuous equation: for a Newton step N,
// Res(P + t N) = (1 - t) Res(P) - t^2 V with V = N G N, so ||Res(P + t N)||_F^2 is the quartic
// f(t) = a (1 - t)^2 - 2 b (1 - t) t^2 + d t^4 (a = ||Res||^2, b = <Res, V>, d = ||V||^2),
// minimized on [0, 2]: a grid, then Newton steps on f'.
double ExactLineSearch(const Matrix& res, const Matrix& V) {
  const double a = res.squaredNorm(), b = (res.array() * V.array()).sum(), d = V.squaredNorm();
  auto f = [&](double t) { return a * (1 - t) * (1 - t) - 2 * b * (1 - t) * t * t + d * t * t * t * t; };
  double best = 1.0, fbest = f(1.0);
  for (int i = 0; i <= 200; ++i) {
    const double t = 0.01 * i;
    if (f(t) < fbest) fbest = f(t), best = t;
  }
  for (int it = 0; it < 20; ++it) {  // polish on f'(t) = 0
    const double t = best;
    const double d1 = -2 * a * (1 - t) - 2 * b * (2 * t - 3 * t * t) + 4 * d * t * t * t;
    const double d2 = 2 * a - 2 * b * (2 - 6 * t) + 12 * d * t * t;
    if (!(d2 > 0)) break;
    const double next = std::clamp(t - d1 / d2, 0.0, 2.0);
    if (f(next) > fbest) break;
    fbest = f(next);
    best = next;
  }
  return best > 0.0 ? best : 1.0;
}

// The closed-loop operator in real Schur form, kept while P moves little: a correction with
// the Schur form of a nearby iterate is a simplified Newton step (it contracts like
// ||dAc|| / sep), and the Schur form is most of a step's cost.
struct Factorization {
  bool valid = false;
  RealSchurForm schur;
  Matrix P_at;  // the iterate whose closed loop was factorized
  Matrix work;
};

// Factorizes Ac (and estimates sep on request) into *f; the spectrum goes to *out.
Status Factor(const RiccatiProblem& pr, const Matrix& Ac, const Matrix& P, bool want_sep,
              Factorization* f, NewtonOutcome* out) {
  std::string error;
  f->valid = Ac.allFinite() && ComputeRealSchur(Ac, &f->schur, &error, true);
  if (!f->valid) {
    out->message = "Newton step: Schur decomposition of the closed loop failed: " + error;
    return Status::kNumericalFailure;
  }
  f->P_at = P;
  // The correction equation is singular when two closed-loop eigenvalues give l_i + l_j = 0
  // (discrete l_i l_j = 1): on the boundary. O(n) for a clearly stable closed loop.
  const ComplexVector& l = f->schur.eigenvalues;
  const double tau = 64.0 * static_cast<double>(std::max<Index>(pr.n, 1)) *
                     std::numeric_limits<double>::epsilon();
  bool regular = true;
  for (Index i = 0; i < pr.n && regular; ++i)
    regular = pr.continuous ? -l(i).real() > tau * std::abs(l(i))
                            : std::norm(l(i)) < 1.0 - tau;
  for (Index i = 0; i < pr.n && !regular; ++i)
    for (Index j = i; j < pr.n; ++j) {
      const double gap = pr.continuous ? std::abs(l(i) + l(j)) : std::abs(1.0 - l(i) * l(j));
      const double size = pr.continuous ? std::max(std::abs(l(i)), std::abs(l(j)))
                                        : std::max(1.0, std::abs(l(i) * l(j)));
      if (gap <= tau * size) {
        f->valid = false;
        out->message = "Newton step: closed-loop eigenvalues " + FormatEigenvalue(l(i)) + " and " +
                       FormatEigenvalue(l(j)) +
                       (pr.continuous ? " give l_i + l_j = 0" : " give l_i l_j = 1");
        return Status::kNoUniqueSolution;
      }
    }
  out->closed_loop_eigenvalues = f->schur.eigenvalues;
  out->sep = out->rcond = std::numeric_limits<double>::quiet_NaN();
  if (want_sep && pr.n > 0) {
    out->sep = EstimateSep(pr.continuous, f->schur.T);
    const double tnorm = f->schur.T.cwiseAbs().colwise().sum().maxCoeff();
    const double lnorm = pr.continuous ? 2.0 * tnorm : tnorm * tnorm + 1.0;
    out->rcond = lnorm > 0 ? out->sep / lnorm : 1.0;
  }
  return Status::kSuccess;
}

// N with Ac N + N Ac^T + res = 0 (discrete N = Ac N Ac^T + res), Ac from the factorization.
Status SolveCorrection(const RiccatiProblem& pr, Factorization* f, const Matrix& res, Matrix* N,
                       NewtonOutcome* out) {
  BartelsStewartSolve(pr.continuous, f->schur.T, &f->schur.U, res, true, N, &f->work);
  if (!N->allFinite()) {
    out->message = "Newton step: the closed-loop Lyapunov operator is singular (closed-loop "
                   "eigenvalues on the boundary)";
    return Status::kNoUniqueSolution;
  }
  return Status::kSuccess;
}
}  // namespace

bool IsStabilizing(const RiccatiProblem& pr, const Matrix& P) {
  Matrix K, Ac;
  ClosedLoop(pr, P, &K, &Ac);
  RealSchurForm schur;
  std::string error;
  if (!Ac.allFinite() || !ComputeRealSchur(Ac, &schur, &error, false)) return false;
  for (Index i = 0; i < pr.n; ++i) {
    const std::complex<double> l = schur.eigenvalues(i);
    if (pr.continuous ? !(l.real() < 0.0) : !(std::abs(l) < 1.0)) return false;
  }
  return true;
}

NewtonOutcome RunNewton(const RiccatiProblem& pr, const NewtonLoop& loop, Matrix* P) {
  NewtonOutcome out;
  Matrix K, Ac, N, previous;
  double last = std::numeric_limits<double>::infinity();
  double last_terms = 0.0;
  Factorization f;
  // Does the factorized closed loop stand for P's (the spectra agree to about 1e-12)?
  auto current = [&] { return f.valid && (*P - f.P_at).norm() <= 1e-12 * P->norm(); };
  for (int k = 0;; ++k) {
    if (CancellationRequested()) {
      out.status = Status::kCancelled;
      out.message = "cancelled";
      return out;
    }
    ClosedLoop(pr, *P, &K, &Ac);
    double terms = 0.0;
    Matrix res;
    if (loop.extended) {
      res = ExtendedResidual(pr, *P, &terms);
      pr.MapToStandard(&res);
    } else {
      res = StandardResidual(pr, *P, K, &terms);
    }
    const double rnorm = res.norm();
    if (!std::isfinite(rnorm) && loop.refinement && k > 0) {
      P->swap(previous);  // a correction that overflowed is undone
      --out.steps;
      out.residual_norm = last;
      out.term_norms = last_terms;
      out.have_closed_loop = current();
      return out;
    }
    if (!std::isfinite(rnorm)) {
      out.status = Status::kNumericalFailure;
      out.message = "Newton: the residual is not finite";
      return out;
    }
    if (loop.refinement && k > 0 && rnorm >= last) {
      // The last correction did not help: keep the previous iterate.
      P->swap(previous);
      --out.steps;
      out.residual_norm = last;
      out.term_norms = last_terms;
      out.have_closed_loop = current();
      return out;
    }
    // Newton as the method: a small residual that no longer decreases has reached the
    // rounding level of P (for an ill-conditioned problem far above eps times the terms'
    // norms, with steps above tolerance); refinement takes it from there.
    if (!loop.refinement && k > 2 && rnorm >= 0.5 * last && rnorm <= 1e-8 * terms)
      out.converged = true;
    out.residual_norm = rnorm;
    out.term_norms = terms;
    const double previous_norm = last;
    last = rnorm;
    last_terms = terms;
    // Refinement at the rounding level of the residual: another correction could not help.
    // Refinement at the rounding floor of the residual's evaluation (4 eps times its terms in
    // double-double, n eps in double), or a kept correction that reduced it less than 4-fold:
    // another (simplified) correction would gain little.
    const double floor = (loop.extended ? 4.0 : static_cast<double>(pr.n)) *
                         std::numeric_limits<double>::epsilon() * terms;
    const bool settled =
        loop.refinement && k > 0 && (rnorm <= floor || rnorm > 0.25 * previous_norm);
    if (k >= loop.max_steps || rnorm == 0.0 || out.converged || settled) {
      out.have_closed_loop = current();
      return out;
    }
    Status st = Status::kSuccess;
    if (!f.valid || (*P - f.P_at).norm() > 1e-8 * P->norm())
      st = Factor(pr, Ac, *P, loop.estimate_condition, &f, &out);
    if (st == Status::kSuccess) st = SolveCorrection(pr, &f, res, &N, &out);
    if (st != Status::kSuccess) {
      out.status = st;
      return out;
    }
    double t = 1.0;
    if (loop.line_search && pr.continuous) {
      const Matrix NG = N * pr.C->transpose();
      const Matrix V = NG * pr.r_llt.solve(NG.transpose());
      t = ExactLineSearch(res, V);
    } else if (loop.line_search) {
      // Backtracking on the residual (the discrete residual is rational in t).
      for (int h = 0; h < 4; ++h) {
        Matrix trial = *P + t * N;
        Symmetrize(&trial);
        Matrix Kt, Act;
        ClosedLoop(pr, trial, &Kt, &Act);
        if (StandardResidual(pr, trial, Kt).norm() < rnorm) break;
        t *= 0.5;
      }
    }
    if (loop.refinement) previous = *P;
    *P += t * N;
    Symmetrize(P);
    ++out.steps;
    const double step = std::abs(t) * N.norm();
    if (loop.tolerance > 0.0 && step <= loop.tolerance * P->norm()) out.converged = true;
  }
}

MethodResult SolveNewton(const RiccatiProblem& pr, const RiccatiOptions& options, Matrix* P) {
  MethodResult result;
  const Index n = pr.n;
  // Kleinman/Hewer start: P = 0 gives K = Ss R^{-1}, Ac = At, stabilizing when At is stable.
  bool start_zero = false;
  if (pr.r_definite) {
    RealSchurForm schur;
    std::string error;
    if (ComputeRealSchur(pr.At, &schur, &error, false)) {
      start_zero = true;
      for (Index i = 0; i < n; ++i) {
        const std::complex<double> l = schur.eigenvalues(i);
        if (pr.continuous ? !(l.real() < 0.0) : !(std::abs(l) < 1.0)) start_zero = false;
      }
    }
  }
  if (start_zero) {
    *P = Matrix::Zero(n, n);
  } else {
    // An unstable open loop needs a stabilizing start: a loose doubling (or schur) solution.
    MethodResult start = pr.r_definite ? SolveDoubling(pr, options, 1e-6, P) : SolveSchur(pr, P);
    if (start.status == Status::kSuccess && pr.r_definite && !IsStabilizing(pr, *P))
      start = SolveDoubling(pr, options, 1e-6, P, DoublingRegularization(pr));
    if (start.status != Status::kSuccess && pr.r_definite) start = SolveSchur(pr, P);
    if (start.status != Status::kSuccess) return start;
    result.iterations += start.iterations;
    result.warnings.push_back(std::string("newton: the open loop is not stable; started from ") +
                              (pr.r_definite ? "a doubling" : "the schur") + " solution");
  }
  NewtonLoop loop;
  loop.max_steps = options.max_iterations;
  loop.tolerance = options.tolerance;
  loop.line_search = options.line_search;
  loop.extended = false;
  loop.refinement = false;
  const NewtonOutcome out = RunNewton(pr, loop, P);
  result.iterations += out.steps;
  if (out.status != Status::kSuccess) {
    result.status = out.status;
    result.message = out.message;
  } else if (!out.converged && out.residual_norm != 0.0) {
    result.status = Status::kNotConverged;
    result.message = "newton did not converge in " + std::to_string(options.max_iterations) +
                     " iterations";
  }
  return result;
}

}  // namespace covprop::internal
