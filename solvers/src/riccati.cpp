// The public Riccati façade: names, options, validation, the standard form (E and the cross
// term removed), method choice and dispatch, refinement, the closed loop and its check, the
// condition estimate and the summary. docs/riccati.md.
#include "covprop/solvers/riccati.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/core/internal/threads.hpp"
#include "covprop/core/internal/validation.hpp"
#include "covprop/solvers/internal/condition.hpp"
#include "covprop/solvers/internal/riccati.hpp"
#include "covprop/solvers/internal/schur.hpp"
#include "covprop/core/internal/symmetric.hpp"
#include "covprop/solvers/internal/outcome_report.hpp"

namespace covprop {

using Eigen::Index;

// ---- names and options ---------------------------------------------------------------------

const char* ToString(RiccatiMethod method) {
  switch (method) {
    case RiccatiMethod::kAuto: return "auto";
    case RiccatiMethod::kDoubling: return "doubling";
    case RiccatiMethod::kNewton: return "newton";
    case RiccatiMethod::kSchur: return "schur";
  }
  return "unknown";
}

bool FromString(const std::string& text, RiccatiMethod* method) {
  for (RiccatiMethod m : {RiccatiMethod::kAuto, RiccatiMethod::kDoubling, RiccatiMethod::kNewton,
                          RiccatiMethod::kSchur})
    if (text == ToString(m)) return *method = m, true;
  return false;
}

std::vector<std::string> RiccatiMethodNames() { return {"auto", "doubling", "newton", "schur"}; }

bool RiccatiOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!(tolerance > 0.0 && tolerance < 1.0)) return fail("tolerance must be in (0, 1)");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (refinement_steps < -1) return fail("refinement_steps must be -1 (auto), 0 or positive");
  if (extended_residual_limit < 0) return fail("extended_residual_limit must be >= 0");
  if (estimate_condition < -1 || estimate_condition > 1)
    return fail("estimate_condition must be -1 (auto), 0 or 1");
  if (condition_auto_limit < 0) return fail("condition_auto_limit must be >= 0");
  return internal::ValidThreadCount(num_threads, error);
}

// ---- reports -------------------------------------------------------------------------------

namespace {

std::string Num(double v, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string ModeText(const RiccatiMode& m) {
  std::string why;
  if (m.undetectable) why = "not seen by the measurements";
  if (m.undriven) why += std::string(why.empty() ? "" : ", ") + "not driven by the noise";
  return internal::FormatEigenvalue(m.eigenvalue) + " (" + why + ")";
}

}  // namespace

std::string RiccatiSummary::BriefReport() const {
  std::ostringstream s;
  s << "covprop riccati " << ToString(kind) << (generalized ? " (generalized)" : "")
    << ", n = " << n << ", p = " << p << ", method " << ToString(method);
  internal::AppendOutcome(&s, status, message, relative_residual, iterations, seconds, warnings,
                          [](double v) { return Num(v); });
  return s.str();
}

std::string RiccatiSummary::FullReport() const {
  std::ostringstream s;
  const bool cont = kind == EquationKind::kContinuous;
  s << "Riccati solve summary\n";
  s << "  equation              " << ToString(kind)
    << (cont ? ": F P + P F' - (P C' + S) R^-1 (P C' + S)' + Q = 0"
             : ": P = A P A' - (A P C' + S)(C P C' + R)^-1 (A P C' + S)' + Q")
    << (generalized ? " (with E)" : "") << "\n";
  s << "  n, p                  " << n << ", " << p << "\n";
  s << "  method                " << ToString(method) << "\n";
  s << "  status                " << ToString(status) << (message.empty() ? "" : ": " + message)
    << "\n";
  s << "  relative residual     " << Num(relative_residual) << "\n";
  s << "  iterations            " << iterations << "\n";
  s << "  refinement steps      " << refinement_steps
    << (extended_residual ? " (double-double residual)" : "") << "\n";
  s << "  rcond estimate        " << (std::isnan(rcond_estimate) ? "not estimated" : Num(rcond_estimate))
    << "\n";
  s << "  forward error bound   "
    << (std::isnan(forward_error_bound) ? "not estimated" : Num(forward_error_bound)) << "\n";
  s << "  closed loop           "
    << (cont ? "max Re " + Num(spectral_abscissa, 6) : "max |l| " + Num(spectral_radius, 6))
    << "\n";
  s << "  time                  " << Num(seconds) << " s\n";
  for (const RiccatiMode& m : modes) s << "  mode                  " << ModeText(m) << "\n";
  for (const auto& w : warnings) s << "  warning               " << w << "\n";
  return s.str();
}

// ---- the solve -----------------------------------------------------------------------------

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kEps = std::numeric_limits<double>::epsilon();
// A closed loop within this (relative to the problem's scale; discrete: of 1) of the boundary
// is diagnosed: a boundary eigenvalue of the pencil is only computed to about sqrt(eps).
constexpr double kNearBoundary = 1e-8;
// `auto` compares all methods on problems up to this size whose rcond estimate is below this.
constexpr Index kAutoCompareLimit = 16;
constexpr double kAutoCompareRcond = 1e-3;


void RequireSize(const Matrix& m, Index rows, Index cols, const char* name) {
  if (m.rows() != rows || m.cols() != cols)
    throw InputError(std::string(name) + " must be " + std::to_string(rows) + " x " +
                     std::to_string(cols) + " (it is " + SizeText(m) + ")");
}

// Q and R must be symmetric; a rounding-level asymmetry is forgiven (its symmetric part used).
Matrix SymmetricInput(const Matrix& M, const char* name, std::vector<std::string>* warnings) {
  if (IsExactlySymmetric(M)) return M;
  const double nrm = M.norm();
  const double asym = nrm > 0 ? (M - M.transpose()).norm() / nrm : 0.0;
  if (asym > 1e-12)
    throw InputError(std::string(name) + " must be symmetric (relative asymmetry " + Num(asym) +
                     ")");
  warnings->push_back(std::string(name) + " is not exactly symmetric (relative asymmetry " +
                      Num(asym) + "): its symmetric part is used");
  Matrix S = M;
  Symmetrize(&S);
  return S;
}

// Smallest eigenvalue of the symmetric R relative to its largest magnitude (1 for p = 0).
double RelativeMinEigenvalue(const Matrix& R) {
  if (R.rows() == 0) return 1.0;
  const Eigen::SelfAdjointEigenSolver<Matrix> es(R, Eigen::EigenvaluesOnly);
  const double big = es.eigenvalues().cwiseAbs().maxCoeff();
  return big > 0 ? es.eigenvalues().minCoeff() / big : 0.0;
}

bool PositiveSemidefinite(const Matrix& M) {
  const Index n = M.rows();
  if (n == 0) return true;
  const double norm1 = M.cwiseAbs().colwise().sum().maxCoeff();
  if (norm1 == 0.0) return true;
  const double delta = 64.0 * n * kEps * norm1;
  Matrix shifted = M;
  shifted.diagonal().array() += delta;
  return Eigen::LLT<Matrix>(shifted).info() == Eigen::Success;
}

// Builds the standard form. False (with a status in *summary) when E cannot be inverted.
bool BuildProblem(internal::RiccatiProblem* pr, bool r_definite, RiccatiSummary* summary) {
  const Index n = pr->n, p = pr->p;
  if (pr->E) {
    pr->e_lu.compute(*pr->E);
    const double piv = pr->e_lu.matrixLU().diagonal().cwiseAbs().minCoeff();
    const double rcond = piv == 0.0 ? 0.0 : pr->e_lu.rcond();
    if (!(rcond > 64.0 * kEps)) {
      summary->status = Status::kNumericalFailure;
      summary->message = "E is singular or too ill-conditioned to invert (rcond " + Num(rcond) + ")";
      return false;
    }
    if (rcond < 1e-8)
      summary->warnings.push_back("E is ill-conditioned (rcond " + Num(rcond) +
                                  "): the reduction to standard form may lose accuracy");
    pr->As = pr->e_lu.solve(*pr->A);
    pr->Qs = *pr->Q;
    pr->MapToStandard(&pr->Qs);
    Symmetrize(&pr->Qs);
    pr->Ss = pr->S ? Matrix(pr->e_lu.solve(*pr->S)) : Matrix::Zero(n, p);
  } else {
    pr->As = *pr->A;
    pr->Qs = *pr->Q;
    pr->Ss = pr->S ? *pr->S : Matrix::Zero(n, p);
  }
  pr->has_s = pr->S != nullptr;
  pr->r_definite = r_definite;
  double gq = 0.0;
  if (r_definite) {
    pr->r_llt.compute(*pr->R);
    pr->G = pr->C->transpose() * pr->r_llt.solve(*pr->C);
    Symmetrize(&pr->G);
    if (pr->has_s) {
      const Matrix Y = pr->r_llt.solve(pr->Ss.transpose());  // R^{-1} Ss^T
      pr->At = pr->As - Y.transpose() * *pr->C;
      pr->Qt = pr->Qs - pr->Ss * Y;
      Symmetrize(&pr->Qt);
    } else {
      pr->At = pr->As;
      pr->Qt = pr->Qs;
    }
    gq = pr->G.norm() * pr->Qt.norm();
  }
  const Matrix& Ao = r_definite ? pr->At : pr->As;
  pr->scale = std::sqrt(Ao.squaredNorm() + gq);
  if (!(pr->scale > 0.0) || !std::isfinite(pr->scale)) pr->scale = 1.0;
  const Matrix& Qo = r_definite ? pr->Qt : pr->Qs;
  if (!PositiveSemidefinite(Qo))
    summary->warnings.push_back(std::string(pr->has_s ? "Q - S R^-1 S'" : "Q") +
                                " is not positive semidefinite: P may not be a covariance");
  return true;
}

// The data of the scaled problem (docs/riccati.md#scaling) and D's diagonal.
struct ScaledData {
  Eigen::VectorXd d;
  Matrix A, C, Q, S, E;
};

// The problem of Pt = D^-1 P D^-1 with D = diag(2^k_i), built like the original. False (the
// original is then solved as it is) when its E turns out too ill-conditioned to invert.
bool BuildScaled(const internal::RiccatiProblem& pr, const std::vector<int>& k, ScaledData* data,
                 internal::RiccatiProblem* scaled) {
  const Index n = pr.n;
  data->d.resize(n);
  for (Index i = 0; i < n; ++i) data->d(i) = std::ldexp(1.0, k[static_cast<std::size_t>(i)]);
  const auto D = data->d.asDiagonal();
  const Eigen::VectorXd di = data->d.cwiseInverse();
  const auto Di = di.asDiagonal();
  data->A = Di * *pr.A * D;
  data->C = *pr.C * D;
  data->Q = Di * *pr.Q * Di;
  if (pr.S) data->S = Di * *pr.S;
  if (pr.E) data->E = Di * *pr.E * D;
  scaled->continuous = pr.continuous;
  scaled->n = pr.n;
  scaled->p = pr.p;
  scaled->A = &data->A;
  scaled->C = &data->C;
  scaled->Q = &data->Q;
  scaled->R = pr.R;
  scaled->S = pr.S ? &data->S : nullptr;
  scaled->E = pr.E ? &data->E : nullptr;
  // Its warnings repeat the original's, which are already in the summary.
  RiccatiSummary discard;
  return BuildProblem(scaled, pr.r_definite, &discard);
}

// After a solve of a problem scaled per state (not uniformly: there every figure is exactly
// the original's), the residual, rcond and bound of the original problem for its P.
void ReportOnOriginal(const internal::RiccatiProblem& pr, const Matrix& P,
                      RiccatiSummary* summary) {
  const Index n = pr.n;
  double numerator = 0.0, denominator = 0.0;
  internal::ContractResidual(pr.continuous, *pr.A, *pr.C, *pr.Q, *pr.R, P, pr.S, pr.E,
                             &numerator, &denominator);
  Matrix residual;  // of the original equation in double-double, when the solve used one
  if (summary->extended_residual) {
    residual = internal::ExtendedResidual(pr, P);
    numerator = residual.norm();
  }
  summary->relative_residual = denominator > 0 ? numerator / denominator : numerator;
  if (std::isnan(summary->rcond_estimate)) return;  // not estimated
  Matrix K, Ac;
  internal::ClosedLoop(pr, P, &K, &Ac);
  internal::RealSchurForm schur;
  std::string error;
  if (!Ac.allFinite() || !internal::ComputeRealSchur(Ac, &schur, &error, false)) return;
  const double sep = internal::EstimateSep(pr.continuous, schur.T);
  const double tnorm = schur.T.cwiseAbs().colwise().sum().maxCoeff();
  const double lnorm = pr.continuous ? 2.0 * tnorm : tnorm * tnorm + 1.0;
  summary->rcond_estimate = lnorm > 0 ? sep / lnorm : 1.0;
  // The bound as in Solve: the standard-form residual and its rounding over sep.
  double terms = denominator;
  const Matrix standard = internal::StandardResidual(pr, P, K, &terms);
  if (!pr.E) terms = denominator;
  double rnorm = standard.norm();
  if (summary->extended_residual) {
    pr.MapToStandard(&residual);
    rnorm = residual.norm();
  }
  const double rounding =
      (summary->extended_residual ? 1.0 : static_cast<double>(n)) * kEps * terms;
  const double pnorm = P.norm();
  summary->forward_error_bound =
      sep > 0.0 && pnorm > 0 ? (rnorm + rounding) / (sep * pnorm) + kEps
                             : std::numeric_limits<double>::quiet_NaN();
}

internal::MethodResult RunMethod(RiccatiMethod method, const internal::RiccatiProblem& pr,
                                 const RiccatiOptions& options, Matrix* P) {
  switch (method) {
    case RiccatiMethod::kNewton: return internal::SolveNewton(pr, options, P);
    case RiccatiMethod::kSchur: return internal::SolveSchur(pr, P);
    case RiccatiMethod::kAuto:
    case RiccatiMethod::kDoubling: break;
  }
  return internal::SolveDoubling(pr, options, options.tolerance, P);
}

void Solve(const internal::RiccatiProblem& pr, const RiccatiOptions& options, Matrix* P,
           RiccatiSummary* summary) {
  const Index n = pr.n;
  RiccatiMethod method = options.method;
  if (method == RiccatiMethod::kAuto)
    method = pr.r_definite ? RiccatiMethod::kDoubling : RiccatiMethod::kSchur;
  internal::MethodResult mr = RunMethod(method, pr, options, P);
  if (options.method == RiccatiMethod::kAuto && method == RiccatiMethod::kDoubling &&
      (mr.status == Status::kNotConverged || mr.status == Status::kNumericalFailure)) {
    summary->warnings.push_back("doubling failed (" + mr.message + "): solved by schur");
    summary->iterations += mr.iterations;
    method = RiccatiMethod::kSchur;
    mr = RunMethod(method, pr, options, P);
  }
  summary->method = method;
  summary->iterations += mr.iterations;
  summary->warnings.insert(summary->warnings.end(), mr.warnings.begin(), mr.warnings.end());
  if (mr.status == Status::kCancelled) {
    summary->status = mr.status;
    summary->message = mr.message;
    return;
  }

  // Refinement (Newton corrections, residual of the original equation in double-double) and
  // the closed loop, whose eigenvalues decide whether P is the stabilizing solution.
  internal::NewtonOutcome refined;
  bool have_residual = false;
  Matrix K, Ac;
  bool definite = false;
  bool have_closed_loop = false;
  double sep = std::numeric_limits<double>::quiet_NaN();
  int want_condition = options.estimate_condition;
  if (want_condition < 0) want_condition = n <= options.condition_auto_limit ? 1 : 0;
  auto refine_and_check = [&]() -> bool {  // false: cancelled
    summary->refinement_steps = 0;
    summary->rcond_estimate = sep = std::numeric_limits<double>::quiet_NaN();
    have_residual = false;
    have_closed_loop = false;
    if (mr.status == Status::kSuccess) {
      internal::NewtonLoop loop;
      loop.max_steps = options.refinement_steps < 0 ? 3 : options.refinement_steps;
      loop.extended = n <= options.extended_residual_limit;
      loop.estimate_condition = want_condition == 1;
      if (loop.max_steps > 0) {
        refined = internal::RunNewton(pr, loop, P);
        summary->refinement_steps = refined.steps;
        have_residual = refined.status == Status::kSuccess;
        summary->extended_residual = loop.extended && have_residual;
        if (refined.status == Status::kCancelled) {
          summary->status = refined.status;
          summary->message = refined.message;
          return false;
        }
        if (refined.status != Status::kSuccess)
          summary->warnings.push_back("refinement stopped: " + refined.message);
      }
    }
    const bool have_p = P->size() == n * n && P->allFinite();
    definite = have_p && internal::ClosedLoop(pr, *P, &K, &Ac);
    // The closed-loop spectrum (and sep) from the last Newton correction's Schur form when
    // there was one, else from a Schur form of Ac here.
    internal::RealSchurForm schur;
    if (have_residual && refined.have_closed_loop) {
      have_closed_loop = true;
      schur.eigenvalues = refined.closed_loop_eigenvalues;
      sep = refined.sep;
      summary->rcond_estimate = refined.rcond;
    } else if (have_p) {
      std::string error;
      have_closed_loop = Ac.allFinite() && internal::ComputeRealSchur(Ac, &schur, &error, false);
      if (!have_closed_loop) {
        summary->warnings.push_back("closed-loop eigenvalues not computed: " + error);
      } else if (want_condition == 1) {
        sep = internal::EstimateSep(pr.continuous, schur.T);
        const double tnorm = schur.T.cwiseAbs().colwise().sum().maxCoeff();
        const double lnorm = pr.continuous ? 2.0 * tnorm : tnorm * tnorm + 1.0;
        summary->rcond_estimate = lnorm > 0 ? sep / lnorm : 1.0;
      }
    }
    if (have_closed_loop) {
      summary->closed_loop_eigenvalues = schur.eigenvalues;
      summary->spectral_abscissa = schur.eigenvalues.real().maxCoeff();
      summary->spectral_radius = schur.eigenvalues.cwiseAbs().maxCoeff();
    }
    return true;
  };
  if (!refine_and_check()) return;
  auto margin_of = [&] {
    return pr.continuous ? summary->spectral_abscissa / pr.scale : summary->spectral_radius - 1.0;
  };
  if (method == RiccatiMethod::kDoubling && mr.status == Status::kSuccess && have_closed_loop &&
      !(margin_of() < 0.0) && (summary->modes = internal::DiagnoseModes(pr)).empty()) {
    // Doubling iterates the Riccati recursion from P = 0, which stays on a non-stabilizing
    // solution when an unstable mode is not driven by the noise: restart with a little noise
    // (only when no mode rules a stabilizing solution out: the noise would invent one).
    summary->warnings.push_back(
        "doubling found a non-stabilizing solution (an unstable mode the noise does not "
        "drive?): restarted with regularized noise");
    mr = internal::SolveDoubling(pr, options, options.tolerance, P,
                                 internal::DoublingRegularization(pr));
    summary->iterations += mr.iterations;
    if (!refine_and_check()) return;
  }
  const double margin = margin_of();
  const bool stabilizing = have_closed_loop && margin < 0.0;
  const bool near_boundary = !(margin < -kNearBoundary);
  if (mr.status != Status::kSuccess || !stabilizing || near_boundary) {
    if (summary->modes.empty()) summary->modes = internal::DiagnoseModes(pr);
    if (mr.status == Status::kSuccess && stabilizing) {
      // Only the margin is small (relative to the problem's scale). An undetectable mode that
      // is stable beyond the accuracy of its eigenvalue (~ n eps scale) stays in the closed
      // loop unchanged and does no harm: badly scaled models (CAREX 2.7) have such modes.
      const double tol = 1e3 * static_cast<double>(n) * kEps;
      auto harmless = [&](const RiccatiMode& m) {
        const double gap = pr.continuous ? -m.eigenvalue.real() / pr.scale
                                         : 1.0 - std::abs(m.eigenvalue);
        return !m.undriven && gap > tol;
      };
      summary->modes.erase(
          std::remove_if(summary->modes.begin(), summary->modes.end(), harmless),
          summary->modes.end());
    }
    if (!summary->modes.empty()) {
      std::string text = "no stabilizing solution: mode";
      text += summary->modes.size() > 1 ? "s " : " ";
      for (size_t k = 0; k < summary->modes.size() && k < 6; ++k)
        text += (k ? ", " : "") + ModeText(summary->modes[k]);
      if (summary->modes.size() > 6)
        text += " and " + std::to_string(summary->modes.size() - 6) + " more";
      summary->status = Status::kNoUniqueSolution;
      summary->message = text;
      return;
    }
    if (mr.status != Status::kSuccess) {
      summary->status = mr.status;
      summary->message = mr.message;
      return;
    }
    if (!stabilizing) {
      // No mode rules a stabilizing solution out, so one may well exist: the method missed it
      // (rounding), which is a numerical failure, not a property of the equation.
      summary->status = Status::kNumericalFailure;
      summary->message =
          have_closed_loop
              ? "no stabilizing solution found: the computed P's closed loop is not stable (" +
                    std::string(pr.continuous ? "max Re " : "max |l| ") +
                    Num(pr.continuous ? summary->spectral_abscissa : summary->spectral_radius,
                        6) +
                    "), and no mode rules a stabilizing solution out"
              : "the closed loop could not be checked";
      return;
    }
    summary->warnings.push_back("the closed loop is close to the stability boundary: the "
                                "solution is ill-conditioned");
  }
  if (!pr.continuous && !definite) {
    summary->status = Status::kNotPositiveDefinite;
    summary->message = "C P C' + R is not positive definite at the solution";
    return;
  }
  summary->status = Status::kSuccess;
  // The contract residual; its numerator from the refinement's double-double residual when
  // there is one (a double evaluation adds rounding noise of eps times the terms' entries).
  double numerator = 0.0, denominator = 0.0;
  internal::ContractResidual(pr.continuous, *pr.A, *pr.C, *pr.Q, *pr.R, *P, pr.S, pr.E,
                             &numerator, &denominator);
  if (summary->extended_residual && have_residual)
    numerator = pr.E ? internal::ExtendedResidual(pr, *P).norm() : refined.residual_norm;
  summary->relative_residual = denominator > 0 ? numerator / denominator : numerator;

  if (want_condition == 1 && std::isfinite(sep) && sep > 0.0) {
    // ||dP|| <~ ||Omega^{-1}|| (||Res|| + its rounding error), plus the rounding of P itself;
    // Res is the standard-form residual (the original one without E).
    double rnorm = have_residual ? refined.residual_norm : numerator;
    double terms = denominator;
    if (pr.E) {
      const Matrix res = internal::StandardResidual(pr, *P, K, &terms);
      if (!have_residual) rnorm = res.norm();
    }
    const double rounding =
        (summary->extended_residual ? 1.0 : static_cast<double>(n)) * kEps * terms;
    const double pnorm = P->norm();
    summary->forward_error_bound = pnorm > 0 ? (rnorm + rounding) / (sep * pnorm) + kEps : 0.0;
    if (summary->rcond_estimate < 1e-10)
      summary->warnings.push_back("the closed-loop operator is ill-conditioned (rcond estimate " +
                                  Num(summary->rcond_estimate) + "): the forward error may be large");
  } else {
    summary->rcond_estimate = std::numeric_limits<double>::quiet_NaN();
  }
}

// `auto`: doubling (or schur), and when that fails without naming a mode that rules a
// stabilizing solution out, or its refined residual stays above the rounding level, or a small
// problem is ill-conditioned, schur and then newton too; the success with the smallest residual
// is kept (docs/riccati.md#methods).
void SolveAuto(const internal::RiccatiProblem& pr, const RiccatiOptions& options, Matrix* P,
               RiccatiSummary* summary) {
  const RiccatiSummary before = *summary;
  Solve(pr, options, P, summary);
  const double limit = std::max(1e-14, 10.0 * static_cast<double>(pr.n) * kEps);
  // A small ill-conditioned problem is solved by every method (cheap there), and the smallest
  // residual kept: near the boundary the methods' forward errors differ by orders (CAREX 2.4).
  auto accurate = [&](const RiccatiSummary& s) {
    const bool ill = pr.n <= kAutoCompareLimit && s.rcond_estimate < kAutoCompareRcond;
    return s.status == Status::kSuccess && s.relative_residual <= limit && !ill;
  };
  for (RiccatiMethod m : {RiccatiMethod::kSchur, RiccatiMethod::kNewton}) {
    if (accurate(*summary) || summary->status == Status::kCancelled || !summary->modes.empty())
      return;
    if (m == summary->method) continue;
    RiccatiOptions other = options;
    other.method = m;
    RiccatiSummary s = before;
    Matrix Pm;
    Solve(pr, other, &Pm, &s);
    const bool better = s.status == Status::kSuccess &&
                        (summary->status != Status::kSuccess ||
                         s.relative_residual < summary->relative_residual);
    if (s.status == Status::kCancelled) {
      *summary = std::move(s);
      *P = std::move(Pm);
      return;
    }
    if (better) {
      const std::string was =
          summary->status == Status::kSuccess
              ? "relative residual " + Num(summary->relative_residual)
              : std::string(ToString(summary->status)) + " (" + summary->message + ")";
      s.warnings.push_back(std::string("auto: ") + ToString(summary->method) + " gave " + was +
                           "; " + ToString(m) + " was more accurate");
      *summary = std::move(s);
      *P = std::move(Pm);
    }
  }
}

}  // namespace

RiccatiSummary SolveRiccati(EquationKind kind, const Matrix& A, const Matrix& C, const Matrix& Q,
                            const Matrix& R, Matrix* P, const RiccatiOptions& options,
                            const Matrix* S, const Matrix* E) {
  const auto start = Clock::now();
  std::string error;
  if (!options.IsValid(&error)) throw InputError("RiccatiOptions: " + error);
  if (!P) throw InputError("SolveRiccati: P must not be null");
  const Index n = A.rows(), p = C.rows();
  RequireSize(A, n, n, "A");
  RequireSize(C, p, n, "C");
  RequireSize(Q, n, n, "Q");
  RequireSize(R, p, p, "R");
  if (S) RequireSize(*S, n, p, "S");
  if (E) RequireSize(*E, n, n, "E");
  RequireFinite(A, "A");
  RequireFinite(C, "C");
  RequireFinite(Q, "Q");
  RequireFinite(R, "R");
  if (S) RequireFinite(*S, "S");
  if (E) RequireFinite(*E, "E");

  RiccatiSummary summary;
  summary.kind = kind;
  summary.method = options.method;
  summary.n = static_cast<int>(n);
  summary.p = static_cast<int>(p);
  summary.generalized = E != nullptr;
  summary.cross_covariance = S != nullptr;
  const Matrix Qsym = SymmetricInput(Q, "Q", &summary.warnings);
  const Matrix Rsym = SymmetricInput(R, "R", &summary.warnings);
  const double rmin = RelativeMinEigenvalue(Rsym);
  const double rtol = 64.0 * static_cast<double>(std::max<Index>(p, 1)) * kEps;
  const bool continuous = kind == EquationKind::kContinuous;
  if (continuous && !(rmin > rtol))
    throw InputError("R must be symmetric positive definite (smallest eigenvalue / largest " +
                     Num(rmin) + ")");
  if (!continuous && rmin < -rtol)
    throw InputError("R must be symmetric positive semidefinite (smallest eigenvalue / largest " +
                     Num(rmin) + ")");

  internal::RiccatiProblem pr;
  pr.continuous = continuous;
  pr.n = n;
  pr.p = p;
  pr.A = &A;
  pr.C = &C;
  pr.Q = &Qsym;
  pr.R = &Rsym;
  pr.S = S;
  pr.E = E;
  internal::WithThreads(options.num_threads, [&] {
    if (n == 0) {
      P->resize(0, 0);
      summary.method = options.method == RiccatiMethod::kAuto ? RiccatiMethod::kDoubling
                                                              : options.method;
      summary.relative_residual = 0.0;
      return;
    }
    if (!BuildProblem(&pr, rmin > rtol, &summary)) return;
    // The state scaling (docs/riccati.md#scaling): the methods solve for Pt = D^-1 P D^-1.
    // Powers of 2 commute with rounding, so residual, rcond and bound are the original's.
    const std::vector<int> k =
        options.balance ? internal::StateScalingExponents(pr) : std::vector<int>();
    ScaledData data;
    internal::RiccatiProblem scaled;
    const internal::RiccatiProblem* use = &pr;
    if (!k.empty() && BuildScaled(pr, k, &data, &scaled)) use = &scaled;
    if (options.method == RiccatiMethod::kAuto) SolveAuto(*use, options, P, &summary);
    else Solve(*use, options, P, &summary);
    if (use == &scaled && P->size() == n * n) {
      *P = data.d.asDiagonal() * *P * data.d.asDiagonal();
      const bool uniform = std::adjacent_find(k.begin(), k.end(), std::not_equal_to<>()) == k.end();
      if (!uniform && summary.status == Status::kSuccess) ReportOnOriginal(pr, *P, &summary);
    }
  });
  if (summary.method == RiccatiMethod::kAuto) summary.method = RiccatiMethod::kDoubling;
  summary.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return summary;
}

}  // namespace covprop
