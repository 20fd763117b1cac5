/// \file
/// PeriodicModelMeasurements (covprop/analysis/filter_steady_state.hpp): a model file's
/// measurements as one set for the discrete filter steady state
/// (docs/analysis.md#steady-state-with-measurements).

#include <cmath>
#include <cstdio>
#include <string>

#include "covprop/analysis/filter_steady_state.hpp"
#include "covprop/core/error.hpp"

namespace covprop {
namespace {

std::string Fmt(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

bool Same(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(a, b); }

}  // namespace

PeriodicMeasurements PeriodicModelMeasurements(const LoadedModel& model) {
  const std::string where = model.source.empty() ? std::string("model") : model.source;
  if (model.measurements.empty()) throw InputError(where + ": the model has no measurements");
  const Eigen::Index n = model.num_states();
  PeriodicMeasurements out;
  out.period = model.measurements.front().schedule.period;
  Eigen::Index rows = 0;
  for (const MeasurementSpec& m : model.measurements) {
    if (!(m.schedule.period > 0))
      throw InputError(where + ": measurement '" + m.name +
                       "' has explicit times only: the steady state needs a period");
    if (!Same(m.schedule.period, out.period))
      throw InputError(where + ": measurement '" + m.name + "': period " +
                       Fmt(m.schedule.period) + " differs from '" +
                       model.measurements.front().name + "' (" + Fmt(out.period) +
                       "): the steady state needs one common period");
    rows += m.size();
  }
  if (model.discrete && model.default_dt && !Same(out.period, *model.default_dt))
    throw InputError(where + ": the measurement period " + Fmt(out.period) +
                     " must be the discrete model's step (dt: " + Fmt(*model.default_dt) + ")");
  out.set.H = Matrix::Zero(rows, n);
  out.set.R = Matrix::Zero(rows, rows);
  Eigen::Index r0 = 0;
  for (const MeasurementSpec& m : model.measurements) {
    out.measurement_names.push_back(m.name);
    out.set.H.middleRows(r0, m.size()) = m.DenseH(n);
    out.set.R.block(r0, r0, m.size(), m.size()) = m.R;
    for (Eigen::Index k = 0; k < m.size(); ++k)
      out.set.names.push_back(m.size() == 1 ? m.name : m.name + "." + std::to_string(k + 1));
    r0 += m.size();
    const MeasurementSchedule& sc = m.schedule;
    const std::string what = "measurement '" + m.name + "': ";
    if (sc.start != 0.0 && !Same(sc.start, sc.period))
      out.warnings.push_back(what + "start " + Fmt(sc.start) + " is ignored (the steady state)");
    if (std::isfinite(sc.stop))
      out.warnings.push_back(what + "stop " + Fmt(sc.stop) +
                             " is ignored (the steady state assumes updates forever)");
    if (!sc.outages.empty())
      out.warnings.push_back(what + "outages are ignored (the steady state)");
    if (!sc.times.empty())
      out.warnings.push_back(what + "explicit times are ignored (the steady state)");
  }
  return out;
}

}  // namespace covprop
