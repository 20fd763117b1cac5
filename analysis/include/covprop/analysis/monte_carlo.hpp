#pragma once
/// \file
/// Monte Carlo validation of a propagated covariance: sample paths of a covprop::LinearModel
/// and ensemble statistics against \f$P_k\f$ (docs/reliability.md, seed section 4.3.9).
///
/// The model \f$\dot x = F x + G w\f$ is discretized once (Van Loan) to
/// \f$x_{k+1} = \Phi x_k + w_k\f$, \f$w_k \sim N(0, Q_d)\f$, and run r draws
/// \f$x_0 = S_0 u\f$, \f$w_k = S_d v_k\f$ with \f$u, v_k \sim N(0, I)\f$ and square-root factors
/// \f$S S^T = P_0\f$, \f$Q_d\f$ (Cholesky; for a singular PSD matrix the eigen factor
/// \f$V \max(\Lambda, 0)^{1/2}\f$). Along with the paths, \f$P_{k+1} = \Phi P_k \Phi^T + Q_d\f$
/// is propagated, and at every recorded step the ensemble gives, per state i,
/// - the ensemble variance about the known (zero) mean, \f$s_i^2 = \frac1N \sum_r x_{r,i}^2\f$,
///   for which \f$N s_i^2 / P_{ii} \sim \chi^2(N)\f$: the two-sided bounds at level
///   `confidence` are \f$P_{ii}\,\chi^2_{(1\mp c)/2}(N) / N\f$;
/// - the ensemble mean \f$\bar x_i\f$, whose bounds are \f$\pm z_{(1+c)/2}\sqrt{P_{ii}/N}\f$;
/// and over all states the ensemble NEES \f$\bar\epsilon = \frac1N \sum_r x_r^T P^+ x_r\f$
/// (\f$P^+\f$ the pseudo-inverse on the numerically nonzero eigenvalues, rank d), with
/// \f$N\bar\epsilon \sim \chi^2(N d)\f$.
///
/// Reproducibility: run r uses its own std::mt19937_64 seeded by a splitmix64 hash of
/// (seed, r) and a fixed Box–Muller transform, and the sums are accumulated exactly (integers
/// on a fixed grid, see MonteCarloSums), so results are bit-for-bit the same whatever the
/// number of threads, and runs split into shards (first_run) merge into exactly the result of
/// one simulation of all runs.

#include <cstdint>
#include <string>
#include <vector>

#include "covprop/core/cancel.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"

namespace covprop {

struct LinearModel;
struct MeasurementSpec;

/// Options of Simulate(); defaults noted.
struct MonteCarloOptions {
  double dt = 0.0;           ///< sampling step [s], finite > 0 (required)
  double duration = 0.0;     ///< simulated time [s], finite >= 0: round(duration / dt) steps
  long long runs = 100;      ///< number of runs N in this shard, >= 1
  long long first_run = 0;   ///< index of this shard's first run (>= 0); runs are
                             ///< [first_run, first_run + runs)
  std::uint64_t seed = 1;    ///< the ensemble's seed
  long long record_every = 1;  ///< statistics every k-th step (>= 1); step 0 and the last
                               ///< step are always recorded
  double confidence = 0.99;  ///< level of the chi-square and mean bands, in (0, 1)
  /// Eigenvalues of P_k below rank_tolerance * max eigenvalue count as zero in the NEES
  /// (default 1e-10).
  double rank_tolerance = 1e-10;
  /// SimulateFilter() only: the simulated measurement noise has covariance
  /// `measurement_noise_scale` · R while the filter's gains and the reference use R. 1
  /// (default) simulates the model; another value (finite > 0) a filter that mismodels R, e.g.
  /// to show that the check detects it.
  double measurement_noise_scale = 1.0;
  /// Threads for the runs: 0 = TBB's default (all cores), 1 = serial, k > 1 = at most k.
  /// The results do not depend on it.
  int num_threads = 0;
  /// Per-call cancellation (core/cancel.hpp): a cancelled token (or the process-wide request)
  /// stops the run with Status::kCancelled at the next check.
  CancellationToken cancel;

  /// False (and a one-line reason naming the field in *error, if not null) for a value
  /// outside the ranges above, measurement_noise_scale not finite > 0, runs > 2^40,
  /// first_run > 2^50, duration / dt > 1e9 steps or
  /// num_threads < 0.
  bool IsValid(std::string* error) const;
};

/// One 128-bit fixed-point sum: the value is `hi * 2^64 + lo` units of 2^-kFractionBits
/// (two's complement). Integer addition is associative, so sums merge exactly in any order.
struct ExactSum {
  static constexpr int kFractionBits = 64;
  std::int64_t hi = 0;
  std::uint64_t lo = 0;
  /// Adds x (rounded to the grid; |x| must be < 2^60).
  void Add(double x);
  void Merge(const ExactSum& other);
  double Value() const;  ///< the sum, rounded to double
  bool operator==(const ExactSum& o) const { return hi == o.hi && lo == o.lo; }
};

/// The mergeable part of an ensemble: exact sums over runs at each recorded step. Every term
/// is scaled before it is summed (x_i by sqrt(P_ii), x_i^2 by P_ii, the NEES by its rank), so
/// the fixed grid (2^-64) is far below double precision for any problem scale.
struct MonteCarloSums {
  long long runs = 0;                    ///< runs summed
  std::vector<long long> steps;          ///< recorded step indices k (time k * dt)
  std::vector<std::vector<ExactSum>> x;  ///< [record][state]: sum of x_i / sqrt(P_ii)
  std::vector<std::vector<ExactSum>> xx;  ///< [record][state]: sum of x_i^2 / P_ii
  std::vector<ExactSum> nees;            ///< [record]: sum of (x^T P^+ x) / d
  /// Adds another shard's sums (same model, dt, steps and record_every: else
  /// covprop::InputError). Exact: any grouping gives the same bits.
  void Merge(const MonteCarloSums& other);
};

/// Ensemble statistics at one recorded step.
struct MonteCarloRecord {
  long long step = 0;
  double time = 0.0;                ///< step * dt [s]
  Vector propagated_variance;       ///< P_ii(t)
  Vector ensemble_variance;         ///< s_i^2 (about the known zero mean)
  Vector variance_lower, variance_upper;  ///< chi-square bounds on s_i^2 at `confidence`
  Vector ensemble_mean;             ///< x̄_i
  Vector mean_bound;                ///< z sqrt(P_ii / N): |x̄_i| should stay below it
  int rank = 0;                     ///< d: rank of P_k used by the NEES
  double nees = 0.0;                ///< ensemble NEES ε̄ (per run, not normalized by d)
  double nees_lower = 0.0, nees_upper = 0.0;  ///< chi-square(N d)/N bounds on ε̄
  /// The same bounds at the per-record level 1 - (1 - c) / nees_checked (Bonferroni): the
  /// family-wise test of MonteCarloSummary::consistent.
  double nees_family_lower = 0.0, nees_family_upper = 0.0;
};

/// Result of Simulate() or Summarize().
struct MonteCarloSummary {
  Status status = Status::kSuccess;
  std::string message;               ///< one line; why it stopped early
  long long runs = 0;                ///< N
  double confidence = 0.0;
  std::vector<MonteCarloRecord> records;
  /// Over all records and states (states with P_ii = 0 excluded): how many ensemble variances
  /// fell outside their bounds, how many means outside theirs, how many NEES values outside
  /// theirs, and how many were checked. At level c about (1 - c) of each should be outside.
  long long variances_checked = 0, variances_outside = 0;
  long long means_outside = 0;
  long long nees_checked = 0, nees_outside = 0;
  /// nees_outside / nees_checked (0 without a check): about 1 - c when the covariance is right.
  double nees_fraction_outside = 0.0;
  /// The global check, free of the multiple-testing problem of the counts above: how many
  /// records' NEES lie outside their family-wise bounds (nees_family_lower/upper, level
  /// 1 - (1 - c)/nees_checked each), and `consistent` = none does. Under the hypothesis that the
  /// covariance is right, P(consistent = false) <= 1 - c whatever the correlation between the
  /// records (`docs/analysis.md#monte-carlo-validation-of-the-filter`).
  long long nees_family_outside = 0;
  bool consistent = true;
  double seconds = 0.0;              ///< simulation time
  std::vector<std::string> warnings;
  MonteCarloSums sums;               ///< the mergeable sums the statistics came from
};

/// Runs the ensemble for `model` from x_0 ~ N(0, P0). Requirements (else
/// covprop::InputError with a one-line reason): model.Validate() passes, P0 n x n symmetric
/// PSD (to rounding) and finite, valid options ("MonteCarloOptions: ..."), and the recorded
/// statistics fit in memory (records * n * n <= 2^26). Polls CancellationRequested() between
/// runs and every 4096 steps.
MonteCarloSummary Simulate(const LinearModel& model, const Matrix& P0,
                          const MonteCarloOptions& options);

/// Turns (merged) sums back into statistics: the same as Simulate() gives for one shard of all
/// those runs. `options` must be those of the shards (dt, duration, record_every, confidence);
/// runs and first_run are ignored.
MonteCarloSummary Summarize(const LinearModel& model, const Matrix& P0,
                           const MonteCarloOptions& options, const MonteCarloSums& sums);

/// Kalman-filter validation of an aided analysis
/// (`docs/analysis.md#monte-carlo-validation-of-the-filter`): each run simulates the truth path as Simulate() does (the same draws), the
/// measurements `z = H x + v`, v ~ N(0, R) (scaled by options.measurement_noise_scale), at their
/// epochs (start + j period and the explicit times, <= stop, outside the outages, on the dt
/// grid) from a second stream of the run, and a Kalman filter from
/// x_hat(0) = 0 with the gains of the propagated covariance (optimal gain and Joseph update
/// at each epoch, the analysis recursion); the statistics are those of the estimation error
/// x - x_hat against that covariance (after the updates of a recorded step). Shards merge as
/// for Simulate() (SummarizeFilter). Throws covprop::InputError as Simulate() does, and for an
/// epoch off the dt grid or gains over 2^26 numbers in all. Without measurements it is
/// Simulate().
MonteCarloSummary SimulateFilter(const LinearModel& model, const Matrix& P0,
                                 const std::vector<MeasurementSpec>& measurements,
                                 const MonteCarloOptions& options);
/// Summarize() for the sums of SimulateFilter() shards. The model, P0 and measurements must be
/// the shards' (their sums are normalized by the shards' own reference covariance, so other
/// ones would only relabel them, not test them).
MonteCarloSummary SummarizeFilter(const LinearModel& model, const Matrix& P0,
                                  const std::vector<MeasurementSpec>& measurements,
                                  const MonteCarloOptions& options, const MonteCarloSums& sums);

/// One sample path of run `run` of the ensemble `seed` (the same path Simulate() uses):
/// column k is x at step k, k = 0..steps. For spectral checks of shaping filters.
Matrix SamplePath(const LinearModel& model, const Matrix& P0, double dt, long long steps,
                  std::uint64_t seed, long long run);

/// A square-root factor S with S S^T = M for a symmetric PSD M: the Cholesky factor when M is
/// positive definite, else V max(Λ, 0)^{1/2} from the eigen decomposition. Throws
/// covprop::InputError when M is not square, not finite, or has an eigenvalue below
/// -1e-10 * max(|Λ|) (not PSD to rounding); `name` is used in the message.
Matrix PsdSquareRoot(const Matrix& M, const std::string& name);

/// Quantile of the chi-square distribution with `dof` > 0 degrees of freedom at probability
/// p in (0, 1), to about 1e-12 relative (regularized incomplete gamma, inverted by bisection
/// and Newton steps).
double ChiSquareQuantile(double p, double dof);
/// Regularized lower incomplete gamma P(a, x), the chi-square CDF being P(dof/2, x/2).
double RegularizedGammaP(double a, double x);
/// Quantile of the standard normal distribution at p in (0, 1).
double NormalQuantile(double p);

/// The splitmix64 finalizer (a bijective 64-bit hash), used to seed run r from (seed, r).
std::uint64_t SplitMix64(std::uint64_t x);

}  // namespace covprop
