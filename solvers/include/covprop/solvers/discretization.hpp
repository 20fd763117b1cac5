#pragma once
/// \file
/// Dense discretization of a continuous-time linear stochastic model.
///
/// Model \f$\dot x = F x + G w\f$, \f$E[w(t) w(s)^T] = Q_c \delta(t - s)\f$, sampled every
/// \f$\Delta t\f$, gives \f$x_{k+1} = \Phi x_k + w_k\f$, \f$E[w_k w_k^T] = Q_d\f$ with
/// \f[ \Phi = e^{F \Delta t}, \qquad
///     Q_d = \int_0^{\Delta t} e^{F s}\, G Q_c G^T e^{F^T s}\, ds . \f]
/// Van Loan's method (seed eqs. 4.134-4.135) computes both from one 2n x 2n matrix exponential;
/// the derivation, the scaling used for large \f$\|F\|\Delta t\f$ and the accuracy of the first
/// order alternative are in docs/discretization.md.

#include <string>
#include <vector>

#include "covprop/core/types.hpp"

namespace covprop {

/// Options of Discretize(). Defaults are what `covprop discretize` uses.
struct DiscretizationOptions {
  enum class Method {
    /// Van Loan: \f$\exp\big(\Delta t\,[[-F, W],[0, F^T]]\big)\f$ with \f$W = G Q_c G^T\f$,
    /// accurate to rounding (scaling-and-squaring Pade exponential).
    kVanLoan,
    /// First order: \f$\Phi = I + F\Delta t\f$, \f$Q_d = W \Delta t\f$. Cheap; local error
    /// \f$O(\Delta t^2)\f$ (seed eq. 4.133 and Example 4.11 show where it fails).
    kTaylor1,
  };
  Method method = Method::kVanLoan;

  /// Van Loan: the exponential is taken at \f$h = \Delta t / 2^s\f$ with the smallest
  /// \f$s \ge 0\f$ such that \f$\|F\|_1 h \le\f$ this, then the pair \f$(\Phi, Q_d)\f$ is doubled
  /// s times. Keeps \f$e^{-F h}\f$ (block (1,1) of Van Loan's exponential) from overflowing for
  /// strongly damped models. Must be finite and > 0 (default 1).
  double max_scaled_norm = 1.0;

  /// Taylor1: warn when \f$\|F\|_1 \Delta t\f$ exceeds this (default 0.1).
  double taylor_warning_threshold = 0.1;

  /// True when the options are consistent; otherwise false and a one-line reason.
  bool IsValid(std::string* error) const;
};

/// "van-loan" or "taylor1".
const char* ToString(DiscretizationOptions::Method method);
/// Parses "van-loan", "taylor1" and "auto" (= van-loan); false on anything else.
bool FromString(const std::string& text, DiscretizationOptions::Method* method);
/// The accepted method names, for help texts ("auto", "van-loan", "taylor1").
std::vector<std::string> DiscretizationMethodNames();

/// Outcome of Discretize(): bad input throws instead.
enum class DiscretizationStatus {
  kSuccess,   ///< Phi and Qd are finite
  kOverflow,  ///< a non-finite entry appeared (e.g. an unstable F over a very long step)
};
const char* ToString(DiscretizationStatus status);

/// The discrete model and how it was obtained.
struct DiscretizationResult {
  Matrix Phi;  ///< n x n state transition exp(F dt) (or I + F dt)
  Matrix Qd;   ///< n x n process noise covariance, exactly symmetric
  std::string method;  ///< "van-loan" or "taylor1"
  DiscretizationStatus status = DiscretizationStatus::kSuccess;
  std::string message;     ///< one line; why it failed
  double seconds = 0.0;    ///< computation time
  int squarings = 0;       ///< Van Loan: doublings s of the scaled step (0 when none needed)
  /// \f$\|Q_d - Q_d^T\|_F / \|Q_d\|_F\f$ before the final symmetrization (0 when Q_d = 0): the
  /// rounding the computation left in a quantity that is symmetric in exact arithmetic.
  double symmetry_defect = 0.0;
  std::vector<std::string> warnings;
};

/// Discretizes \f$\dot x = F x + G w\f$ with white-noise intensity Q_c over the step dt.
///
/// Requirements (else std::invalid_argument with a one-line reason): F square n x n with
/// n >= 1, G n x m, Q_c m x m, every entry finite, dt finite and > 0, valid options.
/// A Q_c that is not symmetric is used as given (W = G Q_c G^T), with a warning, and Q_d is
/// then the symmetric part of the integral.
DiscretizationResult Discretize(const Matrix& F, const Matrix& G, const Matrix& Qc, double dt,
                                const DiscretizationOptions& options = {});
/// Same with G = I (Q_c is n x n).
DiscretizationResult Discretize(const Matrix& F, const Matrix& Qc, double dt,
                                const DiscretizationOptions& options = {});

}  // namespace covprop
