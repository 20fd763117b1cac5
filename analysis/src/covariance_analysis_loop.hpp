#pragma once
/// \file
/// What the covariance-analysis loops (covariance_analysis.cpp: one model; _design.cpp: a design
/// filter on a truth model) share: the resolved input, the update epochs, the option checks.
/// Private to analysis/src.

#include <algorithm>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/solvers/filter.hpp"

namespace covprop::analysis_internal {

using Index = Eigen::Index;

std::string Fmt(double x);
/// Throws InputError("CovarianceAnalysisOptions: " + reason).
[[noreturn]] void Fail(const std::string& reason);
/// Whole number (>= 1) of `step`s in `span` (to 1e-9 relative), else -1.
long long WholeSteps(double span, double step);

// What the loop needs of the model, from either overload.
struct Input {
  LinearModel model;  // a copy: a trajectory rewrites its operating-point entries
  const Matrix* P0 = nullptr;
  bool discrete = false;
  std::string source;  // the model file, for messages ("" without one)
  std::optional<double> file_duration, file_dt;
  std::vector<std::string> units;
  std::vector<Index> nav;
  std::optional<InsCouplingLayout> layout;
  const std::vector<MeasurementSpec>* measurements = nullptr;  // the model file's, if any
};

// One measurement's epochs on the step grid: the periodic ones (steps first, first + every, ...
// <= last, the j-th at time start + j period, what the outages are compared with) merged with
// the explicit times (steps `extra_steps`, times `extra_times`); one epoch per step.
struct Epochs {
  const MeasurementSpec* spec = nullptr;
  long long first = 0, every = 1, last = -1, next = 0;
  long long j = 0;  // index of `next`
  std::vector<long long> extra_steps;
  std::vector<double> extra_times;
  size_t je = 0;  // index of the next explicit epoch
  std::unique_ptr<JosephUpdater> full;  // a full R; diagonal R: the scalar updater
  Matrix H;                             // dense H (full R only)

  bool Pending() const { return next <= last || je < extra_steps.size(); }
  // The step of the next epoch (Pending() must hold).
  long long Next() const {
    const long long periodic = next <= last ? next : -1;
    const long long extra = je < extra_steps.size() ? extra_steps[je] : -1;
    return periodic < 0 ? extra : extra < 0 ? periodic : std::min(periodic, extra);
  }
  bool Due(long long k) const { return Pending() && Next() == k; }
  // Takes the epoch at step Next(): its time (the periodic one when both fall on this step).
  double Take() {
    const long long k = Next();
    double t = 0.0;
    bool have = false;
    if (je < extra_steps.size() && extra_steps[je] == k) {
      t = extra_times[je++];
      have = true;
    }
    if (next <= last && next == k) {
      t = spec->schedule.start + static_cast<double>(j) * spec->schedule.period;
      next += every;
      ++j;
      have = true;
    }
    return have ? t : 0.0;
  }
};

/// The consider states of the options (a state or a whole block per name), increasing.
std::vector<Index> ConsiderStates(const LinearModel& model, const CovarianceAnalysisOptions& o);
/// The epochs of every measurement of `in`; throws InputError for epochs off the dt grid.
std::vector<Epochs> ScheduleUpdates(const Input& in, const CovarianceAnalysisOptions& o,
                                    const CovarianceAnalysisSummary& s);
/// Resolves duration, dt and the strides into `s`; throws InputError for what does not fit.
void Resolve(const Input& in, const CovarianceAnalysisOptions& o, CovarianceAnalysisSummary* s);

/// The design filter's gains on the truth model `truth` (options.design; docs/analysis.md#design-
/// versus-truth).
CovarianceAnalysisSummary RunDesign(Input& truth, const LoadedModel& design,
                                    const CovarianceAnalysisOptions& o);

}  // namespace covprop::analysis_internal
