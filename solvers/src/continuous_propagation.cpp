#include "covprop/solvers/continuous_propagation.hpp"
#include "covprop/core/error.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "covprop/core/cancel.hpp"
#include "covprop/core/internal/symmetric.hpp"
#include "covprop/core/internal/validation.hpp"

namespace covprop {
namespace {

using Clock = std::chrono::steady_clock;
using Index = Eigen::Index;

std::string Number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

void CheckStart(const Matrix& P0, const Vector& mean0, Index n) {
  if (P0.rows() != n || P0.cols() != n)
    throw InputError("P0 is " + SizeText(P0) + " but the model has " +
                                std::to_string(n) + " states");
  if (mean0.size() != 0 && mean0.size() != n)
    throw InputError("the mean has " + std::to_string(mean0.size()) +
                                " entries but the model has " + std::to_string(n) + " states");
  RequireFinite(P0, "P0");
  if (mean0.size()) RequireFinite(Matrix(mean0), "mean0");
}

// One exact step P <- Phi P Phi' + Qd, mu <- Phi mu with reused buffers.
void ExactStep(const Matrix& phi, const Matrix& qd, Matrix* P, Vector* mean, Matrix* tmp) {
  tmp->noalias() = phi * *P;
  P->noalias() = *tmp * phi.transpose();
  *P += qd;
  Symmetrize(P);
  if (mean->size()) *mean = phi * *mean;
}

// Adds a discretization's warnings to the summary, each distinct text once (a trajectory
// repeats the same warning for every segment).
void AddWarnings(const std::vector<std::string>& from, std::vector<std::string>* to) {
  for (const std::string& w : from)
    if (std::find(to->begin(), to->end(), w) == to->end()) to->push_back(w);
}

bool Finite(const Matrix& P, const Vector& mean) {
  return P.allFinite() && (mean.size() == 0 || mean.allFinite());
}

// Dormand-Prince 5(4) tableau.
constexpr double kC[7] = {0, 1.0 / 5, 3.0 / 10, 4.0 / 5, 8.0 / 9, 1, 1};
constexpr double kA[7][6] = {
    {0, 0, 0, 0, 0, 0},
    {1.0 / 5, 0, 0, 0, 0, 0},
    {3.0 / 40, 9.0 / 40, 0, 0, 0, 0},
    {44.0 / 45, -56.0 / 15, 32.0 / 9, 0, 0, 0},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729, 0, 0},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656, 0},
    {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84}};
// b (5th order, = the last row of A) minus b* (4th order): the local error estimate weights.
constexpr double kE[7] = {35.0 / 384 - 5179.0 / 57600,     0,
                          500.0 / 1113 - 7571.0 / 16695,   125.0 / 192 - 393.0 / 640,
                          -2187.0 / 6784 + 92097.0 / 339200, 11.0 / 84 - 187.0 / 2100,
                          -1.0 / 40};

}  // namespace

bool AdaptiveOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!std::isfinite(rel_tol) || !(rel_tol > 0)) return fail("rel_tol must be finite and > 0");
  if (!std::isfinite(abs_tol) || !(abs_tol >= 0)) return fail("abs_tol must be finite and >= 0");
  if (!(initial_step >= 0) || !std::isfinite(initial_step))
    return fail("initial_step must be finite and >= 0");
  if (!(min_step >= 0) || !std::isfinite(min_step)) return fail("min_step must be finite, >= 0");
  if (!(max_step > 0)) return fail("max_step must be > 0");
  if (max_steps < 1) return fail("max_steps must be >= 1");
  for (double b : breakpoints)
    if (!std::isfinite(b)) return fail("breakpoints must be finite");
  return true;
}

void PropagateMean(const Matrix& Phi, Vector* mean, long long steps) {
  if (Phi.rows() != Phi.cols() || Phi.cols() != mean->size())
    throw InputError("PropagateMean: Phi is " + SizeText(Phi) + ", mean has " +
                                std::to_string(mean->size()) + " entries");
  if (steps < 0) throw InputError("PropagateMean: steps must be >= 0");
  Vector tmp(mean->size());
  for (long long k = 0; k < steps; ++k) {
    tmp.noalias() = Phi * *mean;
    mean->swap(tmp);
  }
}

ContinuousPropagationSummary PropagateTimeInvariant(const Matrix& F, const Matrix& G,
                                                   const Matrix& Qc, const Matrix& P0,
                                                   const Vector& mean0, double duration,
                                                   long long steps,
                                                   const DiscretizationOptions& options) {
  if (!std::isfinite(duration) || !(duration > 0))
    throw InputError("duration must be a finite number > 0, got " + Number(duration));
  if (steps < 1) throw InputError("steps must be >= 1");
  CheckStart(P0, mean0, F.rows());
  const auto start = Clock::now();
  ContinuousPropagationSummary r;
  r.P = P0;
  r.mean = mean0;
  const DiscretizationSummary d = Discretize(F, G, Qc, duration / static_cast<double>(steps),
                                            options);
  r.warnings = d.warnings;
  if (d.status != Status::kSuccess) {
    r.status = Status::kOverflow;
    r.message = d.message;
    r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    return r;
  }
  Matrix tmp(F.rows(), F.rows());
  for (long long k = 0; k < steps; ++k) {
    if ((k & 1023) == 1023 && CancellationRequested()) {
      r.status = Status::kCancelled;
      r.message = "cancelled after " + std::to_string(k) + " steps";
      r.t = duration * static_cast<double>(k) / static_cast<double>(steps);
      r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
      return r;
    }
    ExactStep(d.Phi, d.Qd, &r.P, &r.mean, &tmp);
    ++r.steps;
  }
  r.t = duration;
  if (!Finite(r.P, r.mean)) {
    r.status = Status::kOverflow;
    r.message = "P or the mean has non-finite entries";
  }
  r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return r;
}

ContinuousPropagationSummary PropagatePiecewiseConstant(const TimeVaryingModel& model,
                                                       const std::vector<double>& times,
                                                       const Matrix& P0, const Vector& mean0,
                                                       const DiscretizationOptions& options) {
  if (!model) throw InputError("the model function is empty");
  if (times.size() < 2) throw InputError("need at least two times");
  for (size_t k = 0; k < times.size(); ++k) {
    if (!std::isfinite(times[k])) throw InputError("times must be finite");
    if (k && !(times[k] > times[k - 1]))
      throw InputError("times must increase strictly (entry " + std::to_string(k) +
                                  ")");
  }
  const Index n = P0.rows();
  CheckStart(P0, mean0, n);
  const auto start = Clock::now();
  ContinuousPropagationSummary r;
  r.P = P0;
  r.mean = mean0;
  r.t = times.front();
  Matrix F(n, n), W(n, n), tmp(n, n);
  for (size_t k = 0; k + 1 < times.size(); ++k) {
    if ((k & 255) == 255 && CancellationRequested()) {
      r.status = Status::kCancelled;
      r.message = "cancelled at t = " + Number(r.t);
      r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
      return r;
    }
    model(times[k], &F, &W);
    const DiscretizationSummary d = Discretize(F, W, times[k + 1] - times[k], options);
    AddWarnings(d.warnings, &r.warnings);
    if (d.status != Status::kSuccess) {
      r.status = Status::kOverflow;
      r.message = "t = " + Number(times[k]) + ": " + d.message;
      r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
      return r;
    }
    ExactStep(d.Phi, d.Qd, &r.P, &r.mean, &tmp);
    r.t = times[k + 1];
    ++r.steps;
  }
  if (!Finite(r.P, r.mean)) {
    r.status = Status::kOverflow;
    r.message = "P or the mean has non-finite entries";
  }
  r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return r;
}

ContinuousPropagationSummary PropagateAdaptive(const TimeVaryingModel& model, double t0,
                                              double t1, const Matrix& P0, const Vector& mean0,
                                              const AdaptiveOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("AdaptiveOptions: " + why);
  if (!model) throw InputError("the model function is empty");
  if (!std::isfinite(t0) || !std::isfinite(t1) || !(t1 > t0))
    throw InputError("need finite t0 < t1, got " + Number(t0) + ", " + Number(t1));
  const Index n = P0.rows();
  CheckStart(P0, mean0, n);
  const bool has_mean = mean0.size() > 0;
  const auto start = Clock::now();

  std::vector<double> stops;
  for (double b : options.breakpoints)
    if (b > t0 && b < t1) stops.push_back(b);
  std::sort(stops.begin(), stops.end());
  stops.push_back(t1);
  size_t next_stop = 0;

  ContinuousPropagationSummary r;
  r.P = P0;
  r.mean = mean0;
  r.t = t0;
  const double span = t1 - t0;
  const double min_step = options.min_step > 0 ? options.min_step : 1e-12 * span;

  Matrix F(n, n), W(n, n), A(n, n);
  Matrix kP[7], Pstage(n, n), Pnew(n, n), Perr(n, n);
  Vector km[7], mstage(n), mnew(n), merr(n);
  for (int s = 0; s < 7; ++s) {
    kP[s].resize(n, n);
    if (has_mean) km[s].resize(n);
  }
  // Derivative of (P, mu) at time t; a stage at the segment's end is evaluated just before it
  // (left limit), so a jump of F at a breakpoint is never seen inside a step.
  auto derivative = [&](double t, double segment_end, const Matrix& P, const Vector& m,
                        Matrix* dP, Vector* dm) {
    if (t >= segment_end) t = std::nextafter(segment_end, -HUGE_VAL);
    model(t, &F, &W);
    A.noalias() = F * P;
    *dP = A + A.transpose();
    *dP += W;
    if (has_mean) dm->noalias() = F * m;
  };

  double h = options.initial_step;
  if (!(h > 0)) {
    model(t0, &F, &W);
    const double f_norm = F.cwiseAbs().colwise().sum().maxCoeff();
    h = std::min(span, 0.01 / std::max(f_norm, 1.0 / span));
  }
  h = std::min(h, options.max_step);

  while (r.t < t1) {
    if (r.steps >= options.max_steps) {
      r.status = Status::kNotConverged;
      r.message = std::to_string(options.max_steps) + " steps reached t = " + Number(r.t);
      break;
    }
    if ((r.steps & 1023) == 1023 && options.cancel.IsCancelled()) {
      r.status = Status::kCancelled;
      r.message = "cancelled at t = " + Number(r.t);
      break;
    }
    const double seg_end = stops[next_stop];
    bool lands = false;
    double step = h;
    if (r.t + step >= seg_end || seg_end - (r.t + step) < 1e-12 * span) {
      step = seg_end - r.t;
      lands = true;
    }
    for (int s = 0; s < 7; ++s) {
      Pstage = r.P;
      if (has_mean) mstage = r.mean;
      for (int j = 0; j < s; ++j) {
        if (kA[s][j] == 0.0) continue;
        Pstage += (step * kA[s][j]) * kP[j];
        if (has_mean) mstage += (step * kA[s][j]) * km[j];
      }
      if (s == 6) {  // the 5th-order solution is the last stage's argument (FSAL form)
        Pnew = Pstage;
        if (has_mean) mnew = mstage;
      }
      derivative(r.t + kC[s] * step, seg_end, Pstage, mstage, &kP[s], &km[s]);
    }
    Perr.setZero();
    if (has_mean) merr.setZero();
    for (int s = 0; s < 7; ++s) {
      if (kE[s] == 0.0) continue;
      Perr += (step * kE[s]) * kP[s];
      if (has_mean) merr += (step * kE[s]) * km[s];
    }
    double sum = 0.0;
    for (Index j = 0; j < n; ++j)
      for (Index i = 0; i < n; ++i) {
        const double sc =
            options.abs_tol + options.rel_tol * std::max(std::abs(r.P(i, j)), std::abs(Pnew(i, j)));
        const double e = Perr(i, j) / sc;
        sum += e * e;
      }
    Index count = n * n;
    if (has_mean) {
      for (Index i = 0; i < n; ++i) {
        const double sc =
            options.abs_tol + options.rel_tol * std::max(std::abs(r.mean(i)), std::abs(mnew(i)));
        const double e = merr(i) / sc;
        sum += e * e;
      }
      count += n;
    }
    const double err = std::sqrt(sum / static_cast<double>(count));
    if (!std::isfinite(err)) {
      r.status = Status::kOverflow;
      r.message = "non-finite values at t = " + Number(r.t);
      break;
    }
    const double factor =
        err == 0.0 ? 5.0 : std::min(5.0, std::max(0.2, 0.9 * std::pow(err, -0.2)));
    if (err <= 1.0) {
      r.P.swap(Pnew);
      if (options.symmetrize) Symmetrize(&r.P);
      if (has_mean) r.mean.swap(mnew);
      r.t = lands ? seg_end : r.t + step;
      if (lands) ++next_stop;
      ++r.steps;
      // Keep the proposed step after a forced short landing step.
      h = std::min(options.max_step, lands ? std::max(h, step * factor) : step * factor);
    } else {
      ++r.rejected;
      h = step * factor;
      if (h < min_step) {
        r.status = Status::kStepTooSmall;
        r.message = "step " + Number(h) + " below min_step at t = " + Number(r.t);
        break;
      }
    }
  }
  r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return r;
}

}  // namespace covprop
