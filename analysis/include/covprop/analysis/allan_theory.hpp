#pragma once
/// \file
/// The theoretical Allan variance of one output of a continuous linear model
/// \f$\dot x = F x + G w\f$, \f$y = h x + v\f$ (v white of intensity r), exactly, from
/// Van Loan integrals of the model augmented with the integrated output
/// \f$\theta = \int y\,dt\f$ (`docs/allan.md#theory`):
/// \f[ \sigma_A^2(\tau) = \frac{E[(\theta(t+2\tau) - 2\theta(t+\tau) + \theta(t))^2]}{2\tau^2}
///     = \frac{g(\tau)\, P_\infty\, g(\tau)^T + \mathrm{Var}\,N(\tau)}{2\tau^2}, \f]
/// with \f$g = h\Psi(\tau)(e^{F\tau} - I)\f$, \f$\Psi(\tau) = \int_0^\tau e^{Fs}ds\f$, N the
/// part of the second difference driven by the noise inside the two windows, and
/// \f$P_\infty\f$ the limit of the state covariance propagated from P0: stable modes get their
/// stationary covariance (a triangular Lyapunov equation after a reordered complex Schur
/// split), marginal modes (random constants, ramp slopes, sinusoids) keep their P0, random
/// walks are annihilated by g. An output whose Allan variance grows with t (a
/// random walk of the rate's slope, an unstable mode) gets NaN and Status::kNotApplicable.

#include <string>
#include <vector>

#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"

namespace covprop {

struct LinearModel;

/// `points` averaging times, logarithmically spaced from tau_min to tau_max (both included;
/// points = 1 gives {tau_min}). InputError unless 0 < tau_min <= tau_max are finite and
/// 1 <= points <= 1000000 (tau_min < tau_max when points > 1).
std::vector<double> LogTauGrid(double tau_min, double tau_max, int points);

/// Options of TheoreticalAllanVariance(); defaults are what `covprop allan` uses.
struct AllanTheoryOptions {
  /// Stationarity check: the share of the marginal modes (Re lambda >= -1e-9 max(1, |F|max):
  /// random walks, constants, ramps, oscillators, unstable modes) in the second difference's
  /// variance may change between t = 0, tau and 64 tau by at most this fraction of the total
  /// (plus rounding); otherwise the entry is NaN. In (0, 1e-3].
  double tolerance = 1e-9;
  /// Threads over the tau grid (0 = TBB's default); results do not depend on it.
  int num_threads = 0;
  bool IsValid(std::string* error) const;
};

/// Result of TheoreticalAllanVariance().
struct AllanTheorySummary {
  /// kSuccess; kNotApplicable when the Allan variance is not stationary at some tau (those
  /// entries NaN); kCancelled when cancellation was requested.
  Status status = Status::kSuccess;
  std::string message;                 ///< one line: why not kSuccess
  std::string method = "van-loan";     ///< augmented Van Loan integrals + mode split
  double seconds = 0.0;
  std::vector<std::string> warnings;
  std::vector<double> tau;             ///< s
  std::vector<double> avar;            ///< unit^2 (NaN where not stationary)
  std::vector<double> adev() const;    ///< sqrt(avar)
};

/// The Allan variance of y = h x + v (h: 1 x n row as a length-n vector, r >= 0 the
/// intensity of v) at each tau (> 0, finite). P0: n x n covariance of x at t = 0 (symmetric
/// PSD). InputError for invalid model, sizes, non-finite entries, bad taus, invalid options.
AllanTheorySummary TheoreticalAllanVariance(const LinearModel& model, const Matrix& P0,
                                            const Vector& h, double r,
                                            const std::vector<double>& tau,
                                            const AllanTheoryOptions& options = {});

/// The same for the output (row of H, its R) or, when no output has that name, the state
/// named `output` (r = 0). InputError for an unknown name.
AllanTheorySummary TheoreticalAllanVariance(const LinearModel& model, const Matrix& P0,
                                            const std::string& output,
                                            const std::vector<double>& tau,
                                            const AllanTheoryOptions& options = {});

}  // namespace covprop
