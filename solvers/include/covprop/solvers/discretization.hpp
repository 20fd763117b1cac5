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
///
/// Beyond dense Van Loan: the n-th order Taylor series of eq. 4.132 with an a-posteriori error
/// estimate against Van Loan, a structure-aware Van Loan (decoupled blocks separately;
/// block-triangular "sensor drives navigation" coupling through small exponentials), and the
/// discrete measurement model (H_k, R_k) of integrate-and-hold sensors (eqs. 4.136-4.138).

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"

namespace covprop {
struct LinearModel;
}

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
    /// Taylor series of order N = taylor_order (seed eq. 4.132):
    /// \f$\Phi = \sum_{i=0}^{N} (F\Delta t)^i / i!\f$,
    /// \f$Q_d = \sum_{i=1}^{N} Q^{(i)} \Delta t^i / i!\f$ with \f$Q^{(1)} = W\f$,
    /// \f$Q^{(i)} = F Q^{(i-1)} + Q^{(i-1)} F^T\f$. Local error \f$O((\|F\|\Delta t)^{N+1})\f$.
    kTaylor,
    /// Structure-aware Van Loan: the same result as kVanLoan to rounding, computed per
    /// connected component of the pattern of F and W, and within a component with a
    /// block-triangular split (states that are not driven by the others, e.g. sensor errors,
    /// driving the rest, e.g. navigation errors) through exponentials of size
    /// 2(|a| + |c_j|) instead of 2n (docs/discretization.md).
    kStructured,
    /// kStructured when the pattern of F and W has exploitable structure, else kVanLoan.
    kAuto,
  };
  Method method = Method::kVanLoan;

  /// kTaylor: the series order N, 1 <= N <= 30 (default 4). Order 1 is kTaylor1.
  int taylor_order = 4;

  /// Taylor methods: also compute Van Loan and report the relative differences
  /// (DiscretizationSummary::phi_error, qd_error), with a warning when either exceeds
  /// taylor_error_tolerance. Costs one Van Loan discretization (default true).
  bool estimate_error = true;
  /// Taylor methods: warn when the estimated relative error of Phi or Qd exceeds this
  /// (default 1e-2). Must be >= 0.
  double taylor_error_tolerance = 1e-2;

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

/// "van-loan", "taylor1", "taylor", "structured" or "auto".
const char* ToString(DiscretizationOptions::Method method);
/// Parses "auto", "van-loan", "structured", "taylor" and "taylor1"; false on anything else.
bool FromString(const std::string& text, DiscretizationOptions::Method* method);
/// The accepted method names, for help texts.
std::vector<std::string> DiscretizationMethodNames();

/// The discrete model and how it was obtained.
struct DiscretizationSummary {
  Matrix Phi;  ///< n x n state transition exp(F dt) (or I + F dt)
  Matrix Qd;   ///< n x n process noise covariance, exactly symmetric
  /// The method actually used: kVanLoan, kStructured, kTaylor1 or kTaylor (never kAuto: the
  /// one it chose). A Taylor series of order 1 is reported as kTaylor1 whichever was asked.
  DiscretizationOptions::Method method = DiscretizationOptions::Method::kVanLoan;
  /// Order of the Taylor series that ran: 1 for kTaylor1, N for kTaylor, 0 otherwise.
  int taylor_order = 0;
  Status status = Status::kSuccess;
  std::string message;     ///< one line; why it failed
  double seconds = 0.0;    ///< computation time
  int squarings = 0;       ///< Van Loan: doublings s of the scaled step (0 when none needed)
  /// \f$\|Q_d - Q_d^T\|_F / \|Q_d\|_F\f$ before the final symmetrization (0 when Q_d = 0): the
  /// rounding the computation left in a quantity that is symmetric in exact arithmetic.
  double symmetry_defect = 0.0;
  /// Taylor methods with estimate_error: \f$\|\Phi - \Phi_{VL}\|_F / \|\Phi_{VL}\|_F\f$ and
  /// \f$\|Q_d - Q_{d,VL}\|_F / \|Q_{d,VL}\|_F\f$ (absolute when Q_{d,VL} = 0) against Van Loan;
  /// NaN when not estimated.
  double phi_error = std::numeric_limits<double>::quiet_NaN();
  double qd_error = std::numeric_limits<double>::quiet_NaN();
  /// kStructured/kAuto: the independent blocks discretized (1 for dense Van Loan) and the
  /// number of small exponentials taken (1 for dense Van Loan; 0 for Taylor).
  int blocks = 0;
  int exponentials = 0;
  std::vector<std::string> warnings;

  /// The method as `covprop discretize --json` prints it: "van-loan", "structured", "taylor1"
  /// or "taylorN" (N = taylor_order).
  std::string MethodName() const;
};

/// Discretizes \f$\dot x = F x + G w\f$ with white-noise intensity Q_c over the step dt.
///
/// Requirements (else covprop::InputError with a one-line reason): F square n x n with
/// n >= 1, G n x m, Q_c m x m, every entry finite, dt finite and > 0, valid options.
/// A Q_c that is not symmetric is used as given (W = G Q_c G^T), with a warning, and Q_d is
/// then the symmetric part of the integral.
DiscretizationSummary Discretize(const Matrix& F, const Matrix& G, const Matrix& Qc, double dt,
                                const DiscretizationOptions& options = {});
/// Same with G = I (Q_c is n x n).
DiscretizationSummary Discretize(const Matrix& F, const Matrix& Qc, double dt,
                                const DiscretizationOptions& options = {});
/// Same for a model (its F, G, Qc; model.Validate() is not repeated here).
DiscretizationSummary Discretize(const LinearModel& model, double dt,
                                const DiscretizationOptions& options = {});

/// The block partition kStructured uses: independent groups of states (connected components of
/// the undirected pattern of F + F^T + W), each listed in increasing state order. Exposed for
/// tests and diagnostics. W = G Qc G^T.
std::vector<std::vector<Eigen::Index>> IndependentStateGroups(const Matrix& F, const Matrix& W);

/// How a sampled sensor turns its continuous white noise v(t), E[v v^T] = R(t) delta, into v_k.
enum class MeasurementSampling {
  /// Integrate-and-hold that outputs the average over the interval,
  /// \f$z_k = \frac{1}{\Delta t}\int z\,dt\f$ (the usual sampled sensor):
  /// \f$R_k = \bar R / \Delta t\f$, \f$\bar R = \frac{1}{\Delta t}\int R(t)\,dt\f$.
  kAverage,
  /// Integrating sensor that outputs the integral (seed eq. 4.136, v_k = int v dt):
  /// \f$R_k = \bar R\,\Delta t\f$.
  kIntegrate,
};

/// R_k for a constant spectral density R over a step dt (docs/discretization.md derives both
/// forms; the seed's eq. 4.137 "R_k = R-bar" reads R as an already-sampled covariance).
/// Throws covprop::InputError for a non-square or non-finite R or a bad dt.
Matrix DiscretizeMeasurementNoise(const Matrix& R, double dt,
                                  MeasurementSampling sampling = MeasurementSampling::kAverage);
/// R_k for a time-varying spectral density R(t) over [t0, t1]: \f$\bar R\f$ (eq. 4.138) by
/// composite 3-point Gauss-Legendre quadrature on `panels` panels (exact for R(t) polynomial of
/// degree <= 5 per panel), then as above.
Matrix DiscretizeMeasurementNoise(const std::function<Matrix(double)>& R, double t0, double t1,
                                  MeasurementSampling sampling = MeasurementSampling::kAverage,
                                  int panels = 8);

/// The discrete measurement model z_k = H_k x_k + v_k, E[v_k v_k^T] = R_k.
struct DiscreteMeasurement {
  Matrix H;  ///< H_k = H(t_k) (p x n)
  Matrix R;  ///< R_k (p x p)
};
/// H_k and R_k of a model's outputs sampled every dt (R of the model is a spectral density).
DiscreteMeasurement DiscretizeMeasurement(
    const LinearModel& model, double dt,
    MeasurementSampling sampling = MeasurementSampling::kAverage);

}  // namespace covprop
