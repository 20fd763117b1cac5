#pragma once
/// \file
/// Spectral estimates of sampled signals, to check simulated shaping-filter outputs against
/// their analytical PSD and autocorrelation (docs/reliability.md).
///
/// Conventions (those of the model PSDs, seed eq. 4.61): the two-sided power spectral density
/// \f$\Psi(\omega)\f$ in units of x^2 per rad/s, with \f$\psi(\tau) = \frac{1}{2\pi}
/// \int_{-\infty}^{\infty} \Psi(\omega) e^{j\omega\tau} d\omega\f$, so that
/// \f$\psi(0) = \sigma^2\f$. For a first-order Gauss–Markov process, \f$\psi(\tau) =
/// \sigma^2 e^{-\beta|\tau|}\f$ and \f$\Psi(\omega) = 2\sigma^2\beta/(\omega^2 + \beta^2)\f$.
/// A sequence sampled every \f$\Delta t\f$ has the (aliased) spectrum
/// \f$\Psi_d(\omega) = \Delta t \sum_k \psi(k\Delta t) e^{-j\omega k \Delta t}\f$ on
/// \f$|\omega| \le \pi/\Delta t\f$, which is what the Welch estimate estimates.

#include <string>
#include <vector>

#include "covprop/core/types.hpp"

namespace covprop {

/// Options of WelchPsd(); defaults noted.
struct WelchOptions {
  /// Samples per segment L (>= 8; default 256). Frequencies are 2 pi k / (L dt), k = 0..L/2.
  int segment_length = 256;
  /// Overlap of consecutive segments, in [0, 1) (default 0.5: the usual choice with Hann).
  double overlap = 0.5;
  /// Subtract each segment's mean before the transform (default false: the model processes
  /// are zero-mean, and removing the mean biases the lowest bins).
  bool detrend_mean = false;

  /// False (and a one-line reason naming the field in *error, if not null) for
  /// segment_length < 8 or an overlap outside [0, 1).
  bool IsValid(std::string* error) const;
};

/// A Welch PSD estimate.
struct WelchEstimate {
  Vector omega;    ///< rad/s, 0 .. pi/dt, L/2 + 1 values
  Vector psd;      ///< two-sided \f$\hat\Psi(\omega)\f$, x^2 / (rad/s)
  int segments = 0;  ///< K, segments averaged
  /// Equivalent degrees of freedom of each estimate (away from omega = 0 and the Nyquist
  /// frequency): \f$\nu = 2K / (1 + 2\sum_{m=1}^{K-1}(1 - m/K)\rho_m^2)\f$ with \f$\rho_m\f$ the
  /// window's overlap correlation at shift m (Welch 1967). \f$\nu\hat\Psi/\Psi\f$ is about
  /// \f$\chi^2(\nu)\f$; at omega = 0 and the Nyquist frequency the dof are half.
  double dof = 0.0;
};

/// Welch's averaged, Hann-windowed periodogram of the samples `x` (spacing dt > 0). Throws
/// covprop::InputError for invalid options ("WelchOptions: ..."), a bad dt, a non-finite
/// sample, or fewer samples than one segment.
WelchEstimate WelchPsd(const Vector& x, double dt, const WelchOptions& options = {});

/// Sample autocovariance \f$\hat r_k = \frac1N \sum_{i=0}^{N-1-k} (x_i - m)(x_{i+k} - m)\f$,
/// k = 0..max_lag, with m = 0 (default; the model processes are zero-mean) or the sample mean.
/// The biased 1/N form: a positive semi-definite sequence with smaller mean-square error than
/// 1/(N-k). Lag k is at time k dt. Throws covprop::InputError when max_lag >= N, max_lag < 0,
/// or a sample is not finite.
Vector SampleAutocovariance(const Vector& x, int max_lag, bool subtract_mean = false);

/// Bartlett's large-N variance of the sample autocorrelation \f$\hat\rho_k = \hat r_k/\hat r_0\f$
/// of a linear process whose true autocorrelation is `rho` (rho(0) = 1, negligible beyond its
/// end): \f$\mathrm{var}\,\hat\rho_k \approx \frac1N\sum_{m}\big(\rho_{m+k}\rho_{m-k} + \rho_m^2
/// - 4\rho_k\rho_m\rho_{m-k} + 2\rho_k^2\rho_m^2\big)\f$ (sum over all integers m, rho even),
/// for k = 0..rho.size()-1. Returns one variance per lag (0 at k = 0).
Vector BartlettVariance(const Vector& rho, long long n);

}  // namespace covprop
