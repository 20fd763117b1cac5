/// \file
/// AnalyzeCovariance (covprop/analysis/covariance_analysis.hpp): the propagation loop with its
/// records, error budget, trajectory segments, measurement updates, progress and cancellation
/// (docs/analysis.md).

#include "covprop/analysis/covariance_analysis.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/solvers/discretization.hpp"
#include "covprop/solvers/filter.hpp"
#include "covariance_analysis_loop.hpp"
#include "covariance_analysis_update.hpp"

namespace covprop {
namespace {

using namespace analysis_internal;
using Clock = std::chrono::steady_clock;

constexpr long long kPollSteps = 1024;  // steps between cancellation checks (a power of two)

CovarianceAnalysisSummary Run(Input& in, const CovarianceAnalysisOptions& o) {
  CovarianceAnalysisSummary s;
  LinearModel& model = in.model;
  const Index n = model.num_states();
  if (n == 0)
    throw InputError(in.source.empty() ? std::string("the model has no states")
                                       : in.source + ": the model has no states");
  Resolve(in, o, &s);
  s.method = in.discrete ? CovarianceAnalysisMethod::kDiscreteModel
                         : CovarianceAnalysisMethod::kVanLoanBlockPredict;
  const auto& names = model.states.size() == n ? model.states.names() : std::vector<std::string>{};
  for (Index i = 0; i < n; ++i) {
    const size_t k = static_cast<size_t>(i);
    s.state_names.push_back(k < names.size() ? names[k]
                                             : std::string("x").append(std::to_string(i)));
    s.state_units.push_back(k < in.units.size() ? in.units[k] : std::string());
  }
  s.navigation_states = in.nav;
  std::vector<Epochs> epochs = ScheduleUpdates(in, o, s);
  s.consider_states = ConsiderStates(model, o);
  for (const Epochs& e : epochs) s.updates.push_back({e.spec->name, 0, 0});
  const double dt = s.dt;
  const long long steps = s.steps, stride = s.record_stride;
  const Trajectory* trajectory = o.trajectory ? &*o.trajectory : nullptr;

  // Discretization for the current F (re-done when the operating point changes).
  DiscretizationOptions dopt;
  dopt.method = DiscretizationOptions::Method::kAuto;
  Predictor predictor;
  PredictorOptions popt;
  popt.block_sizes = model.states.size() == n ? model.states.BlockSizes() : std::vector<Index>{n};
  popt.kernel.num_threads = o.num_threads;
  auto prepare = [&]() -> bool {
    Matrix phi, qd;
    if (in.discrete) {
      phi = model.F;
      qd = model.G * model.Qc * model.G.transpose();
      qd = 0.5 * (qd + qd.transpose());
    } else {
      const DiscretizationSummary d = Discretize(model, dt, dopt);
      if (d.status != Status::kSuccess) {
        s.status = d.status;
        s.message = "discretization failed: " + d.message;
        return false;
      }
      s.discretize_seconds += d.seconds;
      for (const auto& w : d.warnings)
        if (std::find(s.warnings.begin(), s.warnings.end(), w) == s.warnings.end())
          s.warnings.push_back(w);
      phi = d.Phi;
      qd = d.Qd;
    }
    ++s.discretizations;
    predictor.Prepare(phi, qd, popt);
    return true;
  };

  size_t segment = 0;
  if (trajectory) {
    segment = trajectory->IndexAt(trajectory->start_time());
    ApplyOperatingPoint(*in.layout, OperatingPointOf(trajectory->samples[segment]), &model);
  }
  Matrix& P = s.P;
  P = *in.P0;
  s.records.push_back({0.0, P.diagonal().cwiseMax(0.0).cwiseSqrt()});
  if (!prepare()) return s;

  // The budget: continuous models step exactly over each constant-F run.
  // With updates, one more source per measurement (its noise, K R K^T at its updates); every
  // part goes through the gains of this run (docs/analysis.md#error-budget-with-updates).
  std::unique_ptr<ErrorBudget> budget;
  std::vector<size_t> noise_part(epochs.size());  // the part of each measurement
  if (o.error_budget && !in.discrete) {
    std::vector<BudgetSource> sources = DefaultBudgetSources(model, P);
    for (size_t i = 0; i < epochs.size(); ++i)
      sources.push_back({BudgetSource::Kind::kMeasurement, "meas:" + epochs[i].spec->name,
                         {static_cast<Index>(i)}});
    budget = std::make_unique<ErrorBudget>(model, P, std::move(sources));
    for (size_t j = 0; j < budget->sources().size(); ++j)
      if (budget->sources()[j].kind == BudgetSource::Kind::kMeasurement)
        noise_part[static_cast<size_t>(budget->sources()[j].indices[0])] = j;
  }
  std::unique_ptr<analysis_internal::BudgetGainUpdater> budget_gains;
  if (budget && !epochs.empty())
    budget_gains = std::make_unique<analysis_internal::BudgetGainUpdater>(
        &budget->mutable_parts(), o.num_threads);
  if (budget) {
    s.budget_sources = budget->sources();
    s.budget_records.push_back({0.0, budget->Variances()});
  } else {
    s.budget_stride = 0;
  }
  auto check_budget = [&]() {
    const Matrix total = budget->Total();
    for (Index i = 0; i < n; ++i)
      if (P(i, i) > 0)
        s.budget_check = std::max(s.budget_check, std::abs(total(i, i) - P(i, i)) / P(i, i));
  };
  long long pending = 0;  // steps the budget has not yet taken (same F)
  auto flush_budget = [&]() -> bool {
    if (!budget || pending == 0) return true;
    if (!budget->Advance(model.F, dt * static_cast<double>(pending))) {
      s.status = Status::kOverflow;
      s.message = "error budget: the discretization overflowed";
      return false;
    }
    pending = 0;
    return true;
  };
  auto cancelled = [&]() {
    return CancellationRequested() || (o.cancel_requested && o.cancel_requested());
  };

  // The updates due at step k, in file order; records the predicted and the updated sigmas
  // when k is a record step. False (status set) when an innovation covariance fails.
  analysis_internal::ScalarJosephUpdater scalar;
  scalar.SetConsider(s.consider_states);
  long long next_epoch = epochs.empty() ? -1 : steps + 1;
  for (const Epochs& e : epochs)
    if (e.Pending()) next_epoch = std::min(next_epoch, e.Next());
  auto update = [&](long long k, bool record) -> bool {
    const double t = dt * static_cast<double>(k);
    bool updated = false;
    next_epoch = steps + 1;
    for (size_t i = 0; i < epochs.size(); ++i) {
      Epochs& e = epochs[i];
      if (e.Due(k)) {
        const MeasurementSpec& m = *e.spec;
        const double tj = e.Take();
        if (m.schedule.InOutage(tj)) {
          ++s.updates[i].skipped;
        } else {
          if (!updated && record) {
            s.records.push_back({t, P.diagonal().cwiseMax(0.0).cwiseSqrt(),
                                 CovarianceRecordKind::kPredicted});
          }
          if (!updated && !flush_budget()) return false;  // the parts to this epoch first
          updated = true;
          Matrix K;  // a full R's gain, for the budget
          bool ok = !(e.full && budget_gains) ||
                    analysis_internal::FullGain(P, e.H, m.R, s.consider_states, &K);
          if (ok && e.full && !s.consider_states.empty()) {
            ok = analysis_internal::ConsiderJosephUpdate(&P, e.H, m.R, s.consider_states);
          } else if (ok && e.full) {
            ok = e.full->Update(&P, e.H, m.R).status == Status::kSuccess;
          } else if (ok) {
            for (Index r = 0; r < m.size() && ok; ++r) {
              const MeasurementRow& row = m.rows[static_cast<size_t>(r)];
              ok = scalar.Update(&P, row, m.R(r, r));
              if (ok && budget_gains)
                budget_gains->Scalar(scalar.gain(), row, m.R(r, r), noise_part[i]);
            }
          }
          if (ok && e.full && budget_gains) budget_gains->Full(K, e.H, m.R, noise_part[i]);
          if (!ok) {
            s.status = Status::kNotPositiveDefinite;
            s.message = "measurement '" + m.name + "' at t = " + Fmt(t) +
                        " s: the innovation covariance is not positive definite";
            return false;
          }
          ++s.updates[i].updates;
        }
      }
      if (e.Pending()) next_epoch = std::min(next_epoch, e.Next());
    }
    if (updated && record)
      s.records.push_back(
          {t, P.diagonal().cwiseMax(0.0).cwiseSqrt(), CovarianceRecordKind::kUpdated});
    else if (record)
      s.records.push_back({t, P.diagonal().cwiseMax(0.0).cwiseSqrt()});
    return true;
  };
  if (next_epoch == 0) {  // updates at t = 0: the P0 record becomes the predicted one
    s.records.pop_back();
    if (!update(0, true)) {
      s.steps_done = 0;
      return s;
    }
  }

  const auto loop_start = Clock::now();
  // Ends the run after `done` steps with the status set so far (s is returned by name
  // everywhere, so it is never copied).
  auto stop = [&](long long done) {
    s.steps_done = done;
    s.seconds = std::chrono::duration<double>(Clock::now() - loop_start).count();
  };
  for (long long k = 1; k <= steps; ++k) {
    if (k == 1 || (k & (kPollSteps - 1)) == 0) {
      if (cancelled()) {
        s.status = Status::kCancelled;
        s.message = "cancelled after " + std::to_string(k - 1) + " of " + std::to_string(steps) +
                    " steps (t = " + Fmt(dt * static_cast<double>(k - 1)) + " s)";
        stop(k - 1);
        return s;
      }
      if (k > 1 && o.progress) o.progress(static_cast<double>(k - 1) / static_cast<double>(steps));
    }
    if (trajectory) {
      const double t0 = trajectory->start_time() + dt * static_cast<double>(k - 1);
      const size_t seg = trajectory->IndexAt(t0);
      if (seg != segment) {
        if (!flush_budget()) {
          stop(k - 1);
          return s;
        }
        segment = seg;
        ApplyOperatingPoint(*in.layout, OperatingPointOf(trajectory->samples[segment]), &model);
        if (!prepare()) {
          stop(k - 1);
          return s;
        }
      }
    }
    if (predictor.Predict(&P) != Status::kSuccess) {
      s.status = Status::kOverflow;
      s.message = "the covariance overflowed at t = " + Fmt(dt * static_cast<double>(k)) + " s";
      stop(k - 1);
      return s;
    }
    ++pending;
    const bool record = k % stride == 0 || k == steps;
    if (k == next_epoch) {
      if (!update(k, record)) {
        stop(k);
        return s;
      }
    } else if (record) {
      s.records.push_back({dt * static_cast<double>(k), P.diagonal().cwiseMax(0.0).cwiseSqrt()});
    }
    if (record) {
      if (budget && (k % s.budget_stride == 0 || k == steps)) {
        if (!flush_budget()) {
          stop(k);
          return s;
        }
        check_budget();
        s.budget_records.push_back({dt * static_cast<double>(k), budget->Variances()});
      }
    }
  }
  const bool flushed = flush_budget();  // a no-op: the last step is a budget epoch
  stop(steps);
  if (!flushed) return s;
  if (budget && s.budget_check > 1e-6)
    s.warnings.push_back("error budget: the parts differ from the propagated P by " +
                         Fmt(s.budget_check) + " (relative, worst diagonal entry)");
  if (o.progress) o.progress(1.0);
  return s;
}

}  // namespace

bool CovarianceAnalysisOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  for (const auto& [value, name] : {std::pair{duration, "duration"}, std::pair{dt, "dt"},
                                    std::pair{record_interval, "record_interval"}})
    if (!std::isfinite(value) || value < 0)
      return fail(std::string(name) + " must be finite and >= 0 (0: the default), not " +
                  Fmt(value));
  if (duration > 0 && dt > 0 && WholeSteps(duration, dt) < 0)
    return fail("duration " + Fmt(duration) + " must be a whole number (>= 1) of dt " + Fmt(dt) +
                " steps");
  if (record_interval > 0 && dt > 0 && WholeSteps(record_interval, dt) < 0)
    return fail("record_interval " + Fmt(record_interval) +
                " must be a whole number (>= 1) of dt steps");
  if (budget_every_records < 0) return fail("budget_every_records must be >= 0");
  if (num_threads < 0) return fail("num_threads must be >= 0");
  if (trajectory && trajectory->empty()) return fail("trajectory has no samples");
  if (design && trajectory) return fail("design: not supported along a trajectory");
  return true;
}

const char* ToString(CovarianceAnalysisMethod method) {
  return method == CovarianceAnalysisMethod::kDiscreteModel ? "discrete"
                                                            : "van-loan+block-predict";
}

bool FromString(const std::string& text, CovarianceAnalysisMethod* method) {
  for (auto m : {CovarianceAnalysisMethod::kVanLoanBlockPredict,
                 CovarianceAnalysisMethod::kDiscreteModel})
    if (text == ToString(m)) {
      *method = m;
      return true;
    }
  return false;
}

CovarianceAnalysisSummary AnalyzeCovariance(const LoadedModel& model,
                                            const CovarianceAnalysisOptions& options) {
  Input in;
  in.model = model.model;
  in.P0 = &model.P0;
  in.discrete = model.discrete;
  in.source = model.source;
  in.file_duration = model.default_duration;
  in.file_dt = model.default_dt;
  in.units = model.state_units;
  in.measurements = &model.measurements;
  for (const auto& b : model.blocks)
    if (b.type == "ins")
      for (Index i = 0; i < b.size; ++i) in.nav.push_back(b.offset + i);
  if (in.nav.empty())
    for (Index i = 0; i < model.num_states(); ++i) in.nav.push_back(i);
  // The ins block's layout only once the options and the model are known to fit.
  if (options.trajectory && !model.discrete && model.num_states() > 0 &&
      options.IsValid(nullptr))
    in.layout = FindInsCoupling(model);
  if (options.design) return RunDesign(in, *options.design, options);
  return Run(in, options);
}

CovarianceAnalysisSummary AnalyzeCovariance(const LinearModel& model, const Matrix& P0,
                                            EquationKind kind,
                                            const CovarianceAnalysisOptions& options) {
  model.Validate();
  const Index n = model.num_states();
  if (P0.rows() != n || P0.cols() != n)
    throw InputError("P0 is " + std::to_string(P0.rows()) + " x " + std::to_string(P0.cols()) +
                     " but the model has " + std::to_string(n) + " states");
  if (!P0.allFinite()) throw InputError("P0 has a non-finite entry");
  if (n > 0 && (P0 - P0.transpose()).cwiseAbs().maxCoeff() > 1e-12 * P0.cwiseAbs().maxCoeff())
    throw InputError("P0 is not symmetric");
  if (options.trajectory)
    Fail("a trajectory needs the LoadedModel overload (the model file's ins block)");
  if (options.design) Fail("design: a design model needs the LoadedModel overload");
  const Matrix P0s = 0.5 * (P0 + P0.transpose());
  Input in;
  in.model = model;
  in.P0 = &P0s;
  in.discrete = kind == EquationKind::kDiscrete;
  for (Index i = 0; i < n; ++i) in.nav.push_back(i);
  return Run(in, options);
}

}  // namespace covprop
