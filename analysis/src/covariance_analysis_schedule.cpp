/// \file
/// The option checks and the update schedule of AnalyzeCovariance (covariance_analysis_loop.hpp;
/// docs/analysis.md#measurement-updates).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "covariance_analysis_loop.hpp"
#include "covprop/core/error.hpp"

namespace covprop::analysis_internal {

std::string Fmt(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

[[noreturn]] void Fail(const std::string& reason) {
  throw InputError("CovarianceAnalysisOptions: " + reason);
}

long long WholeSteps(double span, double step) {
  const double ratio = span / step;
  const double r = std::round(ratio);
  if (!(r >= 1) || std::abs(ratio - r) > 1e-9 * std::max(1.0, r) || r > 4e12) return -1;
  return static_cast<long long>(r);
}

// The consider states of the options (a state or a whole block per name), increasing.
std::vector<Index> ConsiderStates(const LinearModel& model, const CovarianceAnalysisOptions& o) {
  std::vector<Index> out;
  for (const std::string& name : o.consider_states) {
    if (const auto i = model.states.Find(name)) {
      out.push_back(*i);
    } else if (const auto b = model.states.FindBlock(name)) {
      const StateBlock& block = model.states.block(*b);
      for (Index i = 0; i < block.size(); ++i) out.push_back(block.offset + i);
    } else {
      Fail("consider_states: no state or block named '" + name + "'");
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

// The epochs of every measurement; throws InputError for epochs off the dt grid.
std::vector<Epochs> ScheduleUpdates(const Input& in, const CovarianceAnalysisOptions& o,
                                    const CovarianceAnalysisSummary& s) {
  std::vector<Epochs> out;
  if (!o.apply_updates || !in.measurements) return out;
  const Index n = in.model.num_states();
  for (const MeasurementSpec& m : *in.measurements) {
    const MeasurementSchedule& sc = m.schedule;
    Epochs e;
    e.spec = &m;
    const std::string what = "measurement '" + m.name + "': ";
    if (sc.period > 0) {
      e.every = WholeSteps(sc.period, s.dt);
      if (e.every < 0)
        Fail(what + "period " + Fmt(sc.period) + " must be a whole number (>= 1) of dt " +
             Fmt(s.dt) + " steps (update epochs lie on the step grid)");
      e.first = sc.start == 0.0 ? 0 : WholeSteps(sc.start, s.dt);
      if (e.first < 0)
        Fail(what + "start " + Fmt(sc.start) + " must be a whole number of dt " + Fmt(s.dt) +
             " steps (update epochs lie on the step grid)");
      e.last = s.steps;
      if (std::isfinite(sc.stop) && e.first <= s.steps) {
        const double span = (sc.stop - sc.start) / sc.period;  // epochs after the first
        const long long count = static_cast<long long>(std::floor(span + 1e-9));
        e.last = std::min(e.last, e.first + count * e.every);
      }
    } else {
      e.first = 0;
      e.last = -1;  // explicit times only
    }
    // Explicit times: on the grid, within stop and the duration; a step is taken once.
    for (const double t : sc.times) {
      if (t > sc.stop || t > s.duration * (1 + 1e-12)) break;
      const long long k = t == 0.0 ? 0 : WholeSteps(t, s.dt);
      if (k < 0)
        Fail(what + "time " + Fmt(t) + " must be a whole number of dt " + Fmt(s.dt) +
             " steps (update epochs lie on the step grid)");
      if (!e.extra_steps.empty() && e.extra_steps.back() == k) continue;
      e.extra_steps.push_back(k);
      e.extra_times.push_back(t);
    }
    e.next = e.first;
    if (!m.DiagonalR()) {
      e.full = std::make_unique<JosephUpdater>();
      e.H = m.DenseH(n);
    }
    out.push_back(std::move(e));
  }
  return out;
}

// Resolves duration, dt and the strides into `s`; throws InputError for what does not fit.
void Resolve(const Input& in, const CovarianceAnalysisOptions& o, CovarianceAnalysisSummary* s) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("CovarianceAnalysisOptions: " + why);
  s->duration = o.duration > 0 ? o.duration : in.file_duration.value_or(0.0);
  s->dt = o.dt > 0 ? o.dt : in.file_dt.value_or(0.0);
  if (!(s->duration > 0)) Fail("duration is required (the model gives no duration:)");
  if (!(s->dt > 0)) Fail("dt is required (the model gives no dt:)");
  if (in.discrete && in.file_dt && std::abs(s->dt - *in.file_dt) > 1e-12 * s->dt)
    Fail("dt " + Fmt(s->dt) + " differs from the step of the discrete model (dt: " +
         Fmt(*in.file_dt) + ")");
  s->steps = WholeSteps(s->duration, s->dt);
  if (s->steps < 0)
    Fail("duration " + Fmt(s->duration) + " must be a whole number (>= 1) of dt " +
         Fmt(s->dt) + " steps");
  if (o.record_interval > 0) {
    s->record_stride = WholeSteps(o.record_interval, s->dt);
    if (s->record_stride < 0)
      Fail("record_interval " + Fmt(o.record_interval) +
           " must be a whole number (>= 1) of dt steps");
  } else {
    s->record_stride = std::max<long long>(1, (s->steps + 999) / 1000);  // about 1000 records
  }
  if (o.trajectory && in.discrete) Fail("a trajectory needs a continuous-time model");
  const long long every = o.budget_every_records > 0
                              ? o.budget_every_records
                              : std::max<long long>(1, (s->steps / s->record_stride + 99) / 100);
  s->budget_stride = s->record_stride * every;  // <= ~100 budget epochs by default
}

}  // namespace covprop::analysis_internal
