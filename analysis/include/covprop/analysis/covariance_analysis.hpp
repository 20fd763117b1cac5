#pragma once
/// \file
/// Covariance analysis of a model over time: the loop behind `covprop analyze`, as one call.
///
/// The covariance is propagated every dt with the block-sparse predict kernel
/// (covprop/solvers/filter.hpp) on \f$(\Phi, Q_d)\f$ from Discretize(..., kAuto) (a
/// `time: discrete` model uses its own \f$\Phi = F\f$, \f$Q_d = G Q_c G^T\f$); the sigma of every
/// state is recorded every record interval. Along a trajectory the operating-point dependent
/// entries of the ins block are rewritten at each trajectory epoch (zero-order hold at the start
/// of each dt step) and re-discretized. The error budget (covprop/analysis/error_budget.hpp)
/// advances by exact Van Loan steps over each run of constant F between budget epochs, and its
/// sum is checked against the propagated P (with updates, every part goes through the same
/// gains and each measurement's noise is one more part). When the model file has measurements
/// (LoadedModel::measurements) and `apply_updates` is on, each is applied at its epochs by the
/// Joseph-form update (sequential sparse scalar updates for a diagonal R, JosephUpdater for a
/// full R), and the predicted and the updated covariance are both recorded at those epochs.
/// docs/analysis.md has the details.
///
///     covprop::LoadedModel m = covprop::LoadModelFile("ins69.yaml");
///     covprop::CovarianceAnalysisOptions o;
///     o.duration = 3600;
///     o.dt = 0.01;
///     o.record_interval = 1;
///     covprop::CovarianceAnalysisSummary s = covprop::AnalyzeCovariance(m, o);
///     if (s.status != covprop::Status::kSuccess) std::cerr << s.message << "\n";
///     // s.records[k].sigma(i): sigma of state i at s.records[k].time

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "covprop/analysis/error_budget.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/models/trajectory.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop {

/// Options of AnalyzeCovariance(); the defaults are what `covprop analyze` uses.
struct CovarianceAnalysisOptions {
  /// Analysis horizon [s], finite; a whole number (>= 1) of dt steps (to 1e-9 relative). 0: the
  /// model file's `duration:` (LoadedModel overload; required otherwise).
  double duration = 0.0;
  /// Propagation step [s], finite. 0: the model file's `dt:` (LoadedModel overload; required
  /// otherwise). A discrete model's step is its `dt:`, which dt must then equal.
  double dt = 0.0;
  /// Sigmas are recorded every this many seconds, a whole number of dt steps; 0: every
  /// max(1, ceil(steps / 1000)) steps (about 1000 records). t = 0 and the last step are always
  /// recorded.
  double record_interval = 0.0;
  /// Operating points along which the ins block's F (and G's white-noise rows) are rewritten,
  /// one per trajectory row (LoadedModel overload of a continuous model with an ins block).
  std::optional<Trajectory> trajectory;
  /// Compute the error budget (continuous models; ignored for discrete ones).
  bool error_budget = true;
  /// A budget epoch every this many records (>= 0); 0: about 100 epochs,
  /// max(1, ceil(floor(steps / record stride) / 100)). The last step is always one.
  long long budget_every_records = 0;
  /// Apply the model file's measurements (LoadedModel::measurements) at their epochs, which must
  /// lie on the dt grid (start and period whole numbers of dt steps; else InputError). False:
  /// the unaided analysis, bitwise as for a model without measurements. With updates applied
  /// the error budget runs through the gains of the run, with one more source per measurement
  /// (`meas:<name>`, its noise K R K^T; `docs/analysis.md#error-budget-with-updates`).
  bool apply_updates = true;
  /// Consider states (Schmidt-Kalman): state names, or block names for all of a block's
  /// states, that the updates carry but do not estimate (their gain rows are zero). Empty: every
  /// state is estimated. Unknown names are an InputError.
  std::vector<std::string> consider_states;
  /// Design versus truth (docs/analysis.md#design-versus-truth): the filter's model. Its
  /// gains come from its own P (its F, noise, P0 and measurements), and the true covariance of
  /// its estimation error is propagated with this (the truth) model through those gains. Each
  /// design state must be a truth state of the same name, each design measurement a truth
  /// measurement of the same name and size (the truth's H and R act on the true error); the
  /// schedule is the design's. Both continuous or both discrete; no trajectory; no error budget
  /// (a warning says so).
  std::optional<LoadedModel> design;
  /// Threads of the predict kernel: 0 = TBB's default, 1 = serial, k > 1 = at most k. The
  /// results do not depend on it.
  int num_threads = 0;
  /// Called every 1024 steps and once at the end of a complete run with the fraction of the
  /// steps done, in (0, 1], non-decreasing; the last call of a complete run has 1.
  std::function<void(double fraction)> progress;
  /// Polled before the first step and every 1024 steps, besides the process-wide flag
  /// (covprop::CancellationRequested()); true stops the run with Status::kCancelled.
  std::function<bool()> cancel_requested;

  /// True when the options are consistent; otherwise false and a one-line reason naming the
  /// field.
  bool IsValid(std::string* error) const;
};

/// How the covariance was propagated.
enum class CovarianceAnalysisMethod {
  kVanLoanBlockPredict,  ///< Discretize(kAuto) per constant F, then the block predict kernel
  kDiscreteModel,        ///< the model's own Phi and Qd (a `time: discrete` model)
};
/// "van-loan+block-predict" or "discrete" (as the JSON of `covprop analyze` prints them).
const char* ToString(CovarianceAnalysisMethod method);
/// Parses a name as printed by ToString; false (and *method unchanged) on anything else.
bool FromString(const std::string& text, CovarianceAnalysisMethod* method);

/// Which covariance a record holds.
enum class CovarianceRecordKind {
  kPropagated,  ///< no update at this time
  kPredicted,   ///< a priori, at an update epoch (followed by the kUpdated record of that time)
  kUpdated,     ///< a posteriori: after every update of this epoch
};

/// The sigma of every state at one recorded time.
struct CovarianceRecord {
  double time = 0.0;  ///< [s] since the start (step * dt)
  Vector sigma;       ///< sqrt(max(P_ii, 0)), n entries, in state units
  CovarianceRecordKind kind = CovarianceRecordKind::kPropagated;
};

/// How often one measurement was applied.
struct MeasurementUpdateCount {
  std::string name;      ///< the measurement's name
  long long updates = 0;  ///< epochs at which it was applied
  long long skipped = 0;  ///< epochs inside an outage (not applied)
};

/// The error budget at one budget epoch.
struct ErrorBudgetRecord {
  double time = 0.0;  ///< [s]
  Matrix variances;   ///< n x sources: column s is the variance each state owes to source s
};

/// What AnalyzeCovariance() computed.
struct CovarianceAnalysisSummary {
  /// kSuccess; kOverflow (the covariance or the budget's discretization overflowed);
  /// kNumericalFailure or another discretization status (a discretization failed);
  /// kNotPositiveDefinite (an innovation covariance had no Cholesky factor; the run stops at
  /// that epoch); kCancelled.
  /// A stopped run keeps the records and P of its last complete step and the budget of its
  /// last complete epoch.
  Status status = Status::kSuccess;
  std::string message;  ///< one line; why the run did not succeed
  CovarianceAnalysisMethod method = CovarianceAnalysisMethod::kVanLoanBlockPredict;
  double duration = 0.0;      ///< [s], as resolved (options or the model file)
  double dt = 0.0;            ///< [s], as resolved
  long long steps = 0;        ///< duration / dt
  long long steps_done = 0;   ///< steps completed (steps unless the run stopped early)
  long long record_stride = 0;  ///< steps between records
  long long budget_stride = 0;  ///< steps between budget epochs (0 without a budget)
  /// Names of the states (the model's; "x<i>" where it has none) and their units (empty where
  /// unknown), n each.
  std::vector<std::string> state_names;
  std::vector<std::string> state_units;
  /// The navigation states (the ins block's states; every state when there is none), the ones
  /// `covprop analyze` prints, plots and budgets.
  std::vector<Eigen::Index> navigation_states;
  /// t = 0, every record_stride steps and the last step (of a complete run); at such a time
  /// with an update, two records: kPredicted, then kUpdated.
  std::vector<CovarianceRecord> records;
  /// Per measurement of the model, in file order, when updates were applied (else empty).
  std::vector<MeasurementUpdateCount> updates;
  /// The consider states (indices, increasing) resolved from the options.
  std::vector<Eigen::Index> consider_states;
  Matrix P;  ///< the covariance after steps_done steps
  /// With a design model: `records`, `P`, state_names, state_units and navigation_states are
  /// those of the design's states and hold the true covariance of the filter's estimation
  /// error; believed_records and believed_P hold the design filter's own (believed) covariance,
  /// at the same times and kinds; truth_states[i] is the truth state of design state i.
  /// Empty without a design.
  std::vector<CovarianceRecord> believed_records;
  Matrix believed_P;
  std::vector<Eigen::Index> truth_states;
  /// The budget: its sources (with updates, a kMeasurement source per measurement of the model,
  /// after the P0 and noise sources) and the table at t = 0, every budget_stride steps and at
  /// the end (after that step's updates).
  /// Empty when it was not computed (error_budget off, or a discrete model).
  std::vector<BudgetSource> budget_sources;
  std::vector<ErrorBudgetRecord> budget_records;
  /// Over the budget epochs after t = 0 and every state with P_ii > 0, the largest
  /// |sum of the parts_ii - P_ii| / P_ii: 0 to rounding (a warning above 1e-6).
  double budget_check = 0.0;
  long long discretizations = 0;  ///< discretizations of (Phi, Qd) (1 + trajectory changes)
  double discretize_seconds = 0.0;
  double seconds = 0.0;  ///< the propagation loop (budget and records included)
  std::vector<std::string> warnings;  ///< the discretization's (each once), the budget check's
};

/// Covariance analysis of a model file's model from its P0 (see the file comment): duration
/// and dt default to the file's `duration:` and `dt:`; the navigation states are the ins
/// block's. Throws covprop::InputError for invalid options (CovarianceAnalysisOptions: ...), a
/// model without states, a missing duration or dt, a discrete model's dt other than its
/// `dt:`, a trajectory with a discrete model or one without an ins block, an operating point
/// the INS model rejects. Polls cancellation (see the options) and reports progress.
CovarianceAnalysisSummary AnalyzeCovariance(const LoadedModel& model,
                                            const CovarianceAnalysisOptions& options);

/// The same for a model and initial covariance P0 (n x n, symmetric, finite) given directly;
/// kind kDiscrete reads the model as x_{k+1} = F x_k + G w_k, E[w_k w_k^T] = Qc per dt. Every
/// state is a navigation state; duration and dt are required; no trajectory.
CovarianceAnalysisSummary AnalyzeCovariance(const LinearModel& model, const Matrix& P0,
                                            EquationKind kind,
                                            const CovarianceAnalysisOptions& options);

}  // namespace covprop
