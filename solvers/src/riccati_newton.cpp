// Newton's method on the Riccati equation (Kleinman continuous, Hewer discrete), on covprop's
// own Lyapunov/Stein solver: with the closed loop Ac = As - K C of the iterate P, the
// correction N solves Ac N + N Ac^T + Res(P) = 0 (discrete: Ac N Ac^T - N + Res(P) = 0). The
// same loop refines the result of any method. docs/riccati.md#newton.
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>

#include "covprop/core/cancel.hpp"
#include "covprop/solvers/internal/riccati.hpp"
#include "covprop/solvers/internal/schur.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop::internal {

using Eigen::Index;

namespace {

void Symmetrize(Matrix* m) { *m = (0.5 * (*m + m->transpose())).eval(); }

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

Status SolveCorrection(const RiccatiProblem& pr, const Matrix& Ac, const Matrix& res, Matrix* N,
                       std::string* message) {
  LyapunovOptions lo;
  lo.method = LyapunovMethod::kBartelsStewart;
  lo.refinement_steps = 0;
  lo.estimate_condition = 0;
  lo.compute_residual = false;
  LyapunovSolver solver(pr.continuous ? EquationKind::kContinuous : EquationKind::kDiscrete, lo);
  solver.compute(Ac);
  const Status st = solver.info() == Status::kSuccess ? solver.solve(res, N) : solver.info();
  if (st != Status::kSuccess) *message = "Newton step: " + solver.summary().message;
  return st;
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
      res = ExtendedResidual(pr, *P);
      pr.MapToStandard(&res);
    } else {
      res = StandardResidual(pr, *P, K, &terms);
    }
    const double rnorm = res.norm();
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
      return out;
    }
    // Newton as the method: a residual at the rounding level that no longer decreases is
    // converged whatever the step size (an ill-conditioned problem has steps above tolerance).
    if (!loop.refinement && k > 1 && rnorm >= 0.5 * last &&
        rnorm <= 1e3 * std::numeric_limits<double>::epsilon() * terms)
      out.converged = true;
    out.residual_norm = rnorm;
    out.term_norms = terms;
    last = rnorm;
    last_terms = terms;
    if (k >= loop.max_steps || rnorm == 0.0 || out.converged) return out;
    const Matrix neg = res;  // the Lyapunov solver solves Ac N + N Ac^T + res = 0
    const Status st = SolveCorrection(pr, Ac, neg, &N, &out.message);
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
