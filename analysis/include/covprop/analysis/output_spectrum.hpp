#pragma once
/// \file
/// Power spectral density and autocorrelation of one output of a model — the call behind
/// `covprop psd` (docs/model-files.md).
///
/// Continuous models (seed eq. 4.61, two-sided, the convention of shaping_filters.hpp, so a
/// white noise of intensity q has \f$\Psi = q\f$):
/// \f[ \Psi(\omega) = h (j\omega I - F)^{-1} G Q_c G^T (j\omega I - F)^{-H} h^T + r, \qquad
///     \psi(\tau) = h e^{F\tau} P_{ss} h^T \;(\tau \ge 0), \f]
/// the autocorrelation without the \f$r\,\delta(\tau)\f$ of the output's white noise. Discrete
/// models: \f$\Psi(\omega) = h (e^{j\omega} I - \Phi)^{-1} G Q_d G^T (\cdot)^H h^T + r\f$ with
/// \f$\omega\f$ in rad/sample and \f$\psi(k) = h \Phi^k P_{ss} h^T\f$ at integer lags.
///
/// The frequency response uses one complex Schur form \f$F = U T U^H\f$, so each frequency
/// costs a triangular solve, O(n^2), not a factorization.

#include <string>
#include <vector>

#include "covprop/core/linear_model.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop {

/// Options of ModelOutputSpectrum(); the defaults are what `covprop psd` uses.
struct OutputSpectrumOptions {
  /// The output (a name of LinearModel::output_names) or state (a full state name) to analyse;
  /// empty: the first output, else the first state.
  std::string output;
  /// Frequency grid, log spaced, `points` frequencies from omega_min to omega_max (rad/s;
  /// rad/sample for discrete models), each finite and >= 0; both given: omega_min < omega_max.
  /// 0 means from F. Continuous, over the nonzero eigenvalues l of F (|l| = 1 when there are
  /// none): omega_min = 0.01 min|l| (at most omega_max / 1000), omega_max =
  /// max(100 max|l|, 1000 omega_min). Discrete: omega_max = pi, omega_min = omega_max / 1000.
  double omega_min = 0.0;
  double omega_max = 0.0;
  /// Number of frequencies and of autocorrelation lags, in [2, 1000000].
  int points = 200;
  /// Largest autocorrelation lag (s; samples for discrete models, rounded to whole lags),
  /// finite and >= 0; 0: 5 / (slowest decay rate), 1 when that is not finite.
  double tau_max = 0.0;

  /// True when the options are consistent; otherwise false and a one-line reason.
  bool IsValid(std::string* error) const;
};

struct OutputSpectrumSummary {
  /// kSuccess, or kNumericalFailure when the Schur form of F did not converge (message).
  /// A model without a steady state is a success without autocorrelation (a warning).
  Status status = Status::kSuccess;
  std::string message;
  EquationKind kind = EquationKind::kContinuous;
  std::string output;          ///< the output or state analysed
  std::string units;           ///< its unit (empty where unknown)
  double white_noise_psd = 0;  ///< r: the output's white-noise intensity (0 for a state)
  double omega_min = 0.0, omega_max = 0.0;  ///< the grid used
  std::vector<double> omega;   ///< `points` frequencies
  std::vector<double> psd;     ///< Psi(omega), (unit)^2 s (unit^2 per rad/sample if discrete)
  /// The model has a steady state: then tau and autocorrelation hold `points` lags and
  /// psi(tau), and variance = h P_ss h^T; otherwise they are empty and variance is NaN.
  bool steady_state = false;
  std::vector<double> tau;
  std::vector<double> autocorrelation;
  double variance = 0.0;
  std::vector<std::string> warnings;
};

/// PSD and autocorrelation of an output of a model file's model (units from the file).
/// Throws covprop::InputError for invalid options, an unknown output name (naming the
/// outputs there are) or a model with neither outputs nor states.
OutputSpectrumSummary ModelOutputSpectrum(const LoadedModel& model,
                                          const OutputSpectrumOptions& options = {});
/// The same for a model given directly (kDiscrete: x_{k+1} = F x_k + G w_k, E[w w^T] = Qc);
/// units are left empty.
OutputSpectrumSummary ModelOutputSpectrum(const LinearModel& model, EquationKind kind,
                                          const OutputSpectrumOptions& options = {});

}  // namespace covprop
