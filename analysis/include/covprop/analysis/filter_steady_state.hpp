#pragma once
/// \file
/// Steady-state Kalman filter covariance of a model with measurements: the stabilizing solution
/// of the continuous Riccati equation (F, G Q_c G^T, H, R dt) and/or of the discrete one at the
/// sample interval dt (Phi, Q_d by Van Loan, R), with the a-priori and a-posteriori sigma of
/// every state, or the states that have no steady state. The aided counterpart of
/// ModelSteadyState (covprop/analysis/steady_state.hpp); `docs/riccati.md#model-level-filter-steady-state`.

#include <string>
#include <utility>
#include <vector>

#include "covprop/core/linear_model.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/solvers/riccati.hpp"

namespace covprop {

/// One scalar measurement z = sum_i c_i x_i + v of a model's states, as a model file's
/// `measurements:` entry gives it (`docs/conventions.md#measurements-in-model-files`: `states:`,
/// `sigma:`).
struct FilterMeasurement {
  std::string name;
  std::vector<std::pair<std::string, double>> states;  ///< (full state name, coefficient c_i)
  double sigma = 0.0;  ///< sigma of the white measurement noise per sample (> 0)
};

/// p measurements over a model's n states: rows of H and their per-sample noise covariance.
struct MeasurementSet {
  std::vector<std::string> names;  ///< one per row of H (empty: named z1, z2, ...)
  Matrix H;                        ///< p x n
  /// p x p covariance of the measurement noise per sample (symmetric positive definite). The
  /// continuous filter uses its spectral density R dt (a sensor averaging over its interval,
  /// MeasurementSampling::kAverage of covprop/solvers/discretization.hpp).
  Matrix R;
};

/// H and R = diag(sigma^2) of `measurements` over the states of `model`. Throws
/// covprop::InputError for an unknown state name, an empty or duplicate measurement name, a
/// sigma that is not finite and > 0 or a non-finite coefficient.
MeasurementSet MakeMeasurementSet(const LinearModel& model,
                                  const std::vector<FilterMeasurement>& measurements);

/// A model file's measurements (LoadedModel::measurements) as one set taken together every
/// `period` (`docs/analysis.md#steady-state-with-measurements`): the discrete filter at that
/// sample interval is their steady state.
struct PeriodicMeasurements {
  /// Every row of every measurement in file order (a measurement of m > 1 rows gives the rows
  /// NAME.1 ... NAME.m), R block diagonal (each measurement's own R).
  MeasurementSet set;
  std::vector<std::string> measurement_names;  ///< the model file's, in file order
  double period = 0.0;                         ///< the common period [s]
  /// What the steady state leaves out: a start other than 0 or the period, a finite stop,
  /// outages, explicit times (one line each).
  std::vector<std::string> warnings;
};

/// The measurements of `model` taken every common period. Throws covprop::InputError when the
/// model has no measurements, when one has explicit times only (no period), when their periods
/// differ (to 1e-9 relative; a steady state of
/// several periods is periodic, not one Riccati equation), or, for a `time: discrete` model,
/// when the period is not its `dt:`.
PeriodicMeasurements PeriodicModelMeasurements(const LoadedModel& model);

/// Options of FilterSteadyState(); defaults solve both equations.
struct FilterSteadyStateOptions {
  /// Sample interval of the measurements [s]; 0 = the model file's `dt:`. Must be finite and
  /// >= 0, and > 0 after that default for a continuous model. Not used by a discrete model
  /// (its step is the sample interval).
  double dt = 0.0;
  /// Solve the continuous filter (continuous models only; skipped with a warning for a
  /// discrete model).
  bool continuous = true;
  /// Solve the discrete filter at dt.
  bool discrete = true;
  /// The dense Riccati solver's options (its num_threads is replaced by num_threads below).
  RiccatiOptions riccati;
  /// 0 = TBB's default, 1 = serial, k > 1 = at most k threads. Results do not depend on it.
  int num_threads = 0;

  /// True when the options are consistent; otherwise false and a one-line reason.
  bool IsValid(std::string* error) const;
};

/// The steady state of one filter equation (continuous or discrete).
struct FilterSteadyStateResult {
  bool solved = false;  ///< the equation was asked for and set up (false: the rest is empty)
  /// kSuccess; kNoUniqueSolution (no stabilizing solution: unsteady_states / riccati.modes say
  /// why); any other status of SolveRiccati.
  Status status = Status::kSuccess;
  std::string message;            ///< one line; empty on success
  std::vector<int> steady_states;    ///< the states P covers, ascending (all on success)
  std::vector<int> unsteady_states;  ///< states without a steady state, ascending
  /// A priori covariance over steady_states: the continuous filter's P, the discrete filter's
  /// predicted P^- (just before an update). Empty when nothing could be solved.
  Matrix P_prior;
  /// A posteriori covariance: P^+ = P^- - P^- H^T (H P^- H^T + R)^{-1} H P^- (discrete); the
  /// same as P_prior for the continuous filter (it has no update instant).
  Matrix P_posterior;
  Vector sigma_prior;      ///< sqrt(max(P_prior_kk, 0)), one per steady state
  Vector sigma_posterior;  ///< sqrt(max(P_posterior_kk, 0))
  Matrix K;                ///< the steady-state gain over steady_states (RiccatiGain)
  RiccatiSummary riccati;  ///< the solve (of the reduced problem when states were left out)
};

struct FilterSteadyStateSummary {
  /// kSuccess: every requested equation has a stabilizing solution over all states.
  /// kNoUniqueSolution: some states have none (named in `message`); otherwise the first
  /// failure among the solved equations (continuous first).
  Status status = Status::kSuccess;
  std::string message;  ///< one line; empty on success
  double dt = 0.0;      ///< the sample interval used (0 for a discrete model)
  std::vector<std::string> state_names;        ///< n
  std::vector<std::string> measurement_names;  ///< p
  FilterSteadyStateResult continuous;
  FilterSteadyStateResult discrete;
  double seconds = 0.0;  ///< wall time of the discretization and the solves
  std::vector<std::string> warnings;

  bool complete() const { return status == Status::kSuccess; }
  /// One line: status, the residuals and iterations of the solves, the time.
  std::string BriefReport() const;
};

/// Steady-state filter covariance of a model file's model (continuous, or `time: discrete`:
/// then F is Phi and G Q_c G^T is Q_d per step) with the measurements `m`. Throws
/// covprop::InputError for invalid options, an invalid model, a dimension mismatch of H
/// (p x n) or R (p x p), a non-finite entry, R not symmetric positive definite, or a continuous
/// model without a sample interval.
FilterSteadyStateSummary FilterSteadyState(const LoadedModel& model, const MeasurementSet& m,
                                           const FilterSteadyStateOptions& options = {});
/// The same for a model given directly; kind kDiscrete reads it as x_{k+1} = F x_k + G w_k,
/// E[w_k w_k^T] = Qc (options.dt is then ignored).
FilterSteadyStateSummary FilterSteadyState(const LinearModel& model, EquationKind kind,
                                           const MeasurementSet& m,
                                           const FilterSteadyStateOptions& options = {});

}  // namespace covprop
