#pragma once
/// \file
/// Fit of a sensor noise model to an empirical Allan variance (`docs/allan.md#fit`): least
/// squares on the whole curve in log Allan variance, the data corrected for the mean of
/// ln(chi^2_edf / edf) and weighted by its variance psi'(edf / 2), generalized by the
/// correlation between tau points of the fitted model's estimates, using the model's exact
/// theoretical Allan variance (closed forms of each term, the same as
/// TheoreticalAllanVariance() of the model FittedAllanModel() builds). Terms:
///  - `white`: rate white noise of PSD q (ARW / VRW), q / tau;
///  - `gm` (repeatable: `gm`, `gm2`, ...): first-order Gauss–Markov (sigma, tau_c) for the
///    bias instability;
///  - `rrw`: rate random walk of PSD q, q tau / 3;
///  - `quant`: quantization noise Q (white noise of the increments), 3 Q^2 / tau^2 (no
///    linear model has it: it stays out of FittedAllanModel());
///  - `ramp`: rate ramp R (a random slope), R^2 tau^2 / 2.

#include <string>
#include <vector>

#include "covprop/core/linear_model.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"

namespace covprop {

struct AllanDataSummary;

/// One term of an Allan model with its parameters (SI: q in unit^2 s, sigma in unit, tau_c
/// in s, Q in unit s, R in unit / s).
struct AllanTerm {
  enum class Kind { kWhite, kGaussMarkov, kRateRandomWalk, kQuantization, kRamp } kind;
  std::vector<double> value;        ///< white/rrw: {q}; gm: {sigma, tau_c}; quant: {Q}; ramp: {R}
  std::vector<double> uncertainty;  ///< standard uncertainties of `value` (linearized)
  /// Profile-likelihood interval of each value at AllanFitOptions::interval_z (FitAllanModel
  /// only; empty otherwise): lower 0 where the data allow the term to vanish (a one-sided upper
  /// bound), upper +inf where they bound it from below only.
  std::vector<double> lower, upper;
};

/// The Allan variance of a sum of independent terms at tau (closed forms above).
double AllanModelVariance(const std::vector<AllanTerm>& terms, double tau);

/// Covariance of the relative errors (A_est - A) / A of overlapping estimates at `tau` from
/// `samples` samples of period tau0, for a Gaussian process with the terms' spectrum (large-
/// record approximation; the ramp is left out): the correlation between tau points that the
/// fit's weights use. InputError unless tau0 > 0, tau0 <= tau < N tau0 / 2 and the model's
/// Allan variance is positive at every tau.
Matrix AllanEstimateCovariance(const std::vector<AllanTerm>& terms, const std::vector<double>& tau,
                               double tau0, long long samples);

/// Parses a model kind: a comma-separated list of terms ("white,gm,rrw"), or a preset:
/// "gyro" / "accel" = white,gm,rrw; "gyro+quant" = white,gm,rrw,quant. InputError otherwise.
std::vector<AllanTerm::Kind> ParseAllanModelKind(const std::string& text);
const char* ToString(AllanTerm::Kind kind);  ///< "white", "gm", "rrw", "quant", "ramp"

/// Options of FitAllanModel().
struct AllanFitOptions {
  int max_iterations = 200;   ///< Levenberg–Marquardt iterations, >= 1
  /// Scale the parameter covariance by max(1, chi^2 / dof) (the tau points are correlated).
  bool scale_by_chi2 = true;
  /// Generalized least squares with the correlation between the tau points of the fitted
  /// model's estimates (AllanEstimateCovariance(); needs the data's samples and tau0).
  bool correlated = true;
  /// Profile-likelihood intervals where chi^2 (scaled as the covariance) rises by interval_z^2
  /// over its minimum, the others refitted: 3 = the 99.73 % level of a Gaussian parameter;
  /// 0 = none. Finite, >= 0.
  double interval_z = 3.0;
  bool IsValid(std::string* error) const;
};

/// Result of FitAllanModel().
struct AllanFitSummary {
  Status status = Status::kSuccess;  ///< kSuccess, kNotConverged, kNumericalFailure
  std::string message;
  std::string method = "weighted-log-least-squares";
  double seconds = 0.0;
  std::vector<std::string> warnings;
  std::vector<AllanTerm> terms;      ///< fitted parameters, uncertainties and intervals
  double interval_z = 0.0;           ///< the options' interval_z of terms' lower/upper
  double chi2 = 0.0;                 ///< sum of squared weighted residuals
  int dof = 0;                       ///< points - parameters
  double reduced_chi2 = 0.0;         ///< chi2 / dof (about 1 for a good fit)
  double inside_fraction = 0.0;      ///< fraction of points whose band holds the model
  std::vector<double> avar;          ///< the fitted model at the data's tau
  int iterations = 0;
};

/// Fits `kinds` to axis `axis` of `data`. InputError: bad axis, unknown terms, fewer points
/// than parameters + 1, invalid options.
AllanFitSummary FitAllanModel(const AllanDataSummary& data, int axis,
                              const std::vector<AllanTerm::Kind>& kinds,
                              const AllanFitOptions& options = {});

/// The fitted terms as a linear model with one output `output` (white noise as its R, every
/// other term a shaping filter block `<output>.<term>`) and its initial covariance (quant is
/// skipped with a warning in *warnings). TheoreticalAllanVariance() of it equals
/// AllanModelVariance() of the terms (without quant).
LinearModel FittedAllanModel(const std::vector<AllanTerm>& terms, const std::string& output,
                             Matrix* P0, std::vector<std::string>* warnings = nullptr);

/// The fitted model in the model-file format (docs/model-files.md): shaping-filter blocks
/// summed into one output, SI keys, the unit of each value and the datasheet figure in a
/// comment. `unit` is the output's unit ("rad/s" gyro, "m/s^2" accelerometer).
std::string FittedAllanModelYaml(const AllanFitSummary& fit, const std::string& name,
                                 const std::string& unit);

}  // namespace covprop
