#pragma once
/// \file
/// The shaping-filter library: the scalar random processes navigation engineers model sensor
/// errors and disturbances with, each as a plain parameter struct holding what an engineer
/// holds (sigma and correlation time, noise PSD, natural frequency and damping, ...).
///
/// Conventions (seed chapter, docs/conventions.md): a continuous model is
/// \f$\dot x = F x + G w\f$, \f$E[w(t)w(s)] = Q_c\,\delta(t-s)\f$, output \f$y = H x\f$ (the
/// process value). Autocorrelation and PSD are a two-sided Fourier pair
/// \f[ \psi(\tau) = E[y(t) y(t+\tau)] = \frac{1}{2\pi}\int_{-\infty}^{\infty}
///     \Psi(\omega)\, e^{j\omega\tau}\, d\omega, \qquad
///     \Psi(\omega) = \int_{-\infty}^{\infty} \psi(\tau)\, e^{-j\omega\tau}\, d\tau, \f]
/// so that the variance is \f$\psi(0) = \frac{1}{2\pi}\int\Psi\,d\omega\f$ and a white noise of
/// intensity q has \f$\Psi = q\f$. Units: rad/s for omega, s for tau.
///
/// Every struct offers the same members:
///  - `IsValid(std::string* error)`: parameters usable (positive sigmas, taus, ...); false and
///    a one-line reason naming the parameter otherwise;
///  - `Model(block_name)`: the continuous model as a covprop::LinearModel whose states form one
///    block `block_name` (local names as listed per struct), one noise `<block>.w` (none for
///    noise-free filters) and one output `<block>.y` with H = the process value;
///  - `Autocorrelation(tau)`, `Psd(omega)`: the closed forms (stationary filters only;
///    nonstationary ones throw covprop::InputError); Dirac deltas are returned as +infinity at
///    their support and 0 elsewhere;
///  - `SteadyVariance()`: psi(0), std::nullopt where there is none (nonstationary, or white
///    noise whose variance is infinite);
///  - `StationaryCovariance()`: the state covariance P with F P + P F' + G Qc G' = 0 (or the
///    ensemble covariance for noise-free stationary processes), std::nullopt where none;
///  - `InitialCovariance()`: StationaryCovariance() where it exists, else diag of the initial
///    sigmas the struct holds (default 0);
///  - `Discrete(dt)`: the exact closed-form Phi = e^{F dt} and
///    \f$Q_d = \int_0^{dt} e^{F s} G Q_c G^T e^{F^T s} ds\f$.
/// Invalid parameters make these members throw covprop::InputError with IsValid's reason.
/// The math, the table of every filter and the departures from the seed's print are in
/// docs/shaping-filters.md.

#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "covprop/core/types.hpp"
#include "covprop/core/linear_model.hpp"

namespace covprop {

/// A discrete model x_{k+1} = Phi x_k + w_k, E[w_k w_k'] = Qd.
struct DiscreteModel {
  Matrix Phi;
  Matrix Qd;
};

/// White noise of two-sided PSD q: \f$\psi = q\,\delta(\tau)\f$, \f$\Psi = q\f$ (Table 4.1,
/// corrected, `docs/references.md#corrections`: delta, not delta squared). It has no state:
/// Model() gives 0 states and one output
/// `<block>.y` whose output noise R = q. No steady variance (infinite), no Discrete().
struct WhiteNoise {
  double q = 0.0;  ///< PSD (units^2 / Hz = units^2 s), >= 0
  bool IsValid(std::string* error) const;
  LinearModel Model(const std::string& block_name) const;
  double Autocorrelation(double tau) const;  ///< +inf at 0 (q delta), 0 elsewhere
  double Psd(double omega) const;            ///< q
  std::optional<double> SteadyVariance() const { return std::nullopt; }
};

/// Random constant: x' = 0, x(0) ~ N(0, sigma^2). Stationary in the ensemble sense:
/// \f$\psi(\tau) = \sigma^2\f$, \f$\Psi(\omega) = 2\pi\sigma^2\delta(\omega)\f$. No noise input
/// (G is 1 x 0). Phi = 1, Qd = 0. States: {"x"}.
struct RandomConstant {
  double sigma = 0.0;  ///< > 0
  bool IsValid(std::string* error) const;
  LinearModel Model(const std::string& block_name) const;
  double Autocorrelation(double tau) const;  ///< sigma^2
  double Psd(double omega) const;            ///< +inf at 0, 0 elsewhere
  std::optional<double> SteadyVariance() const;
  std::optional<Matrix> StationaryCovariance() const;
  Matrix InitialCovariance() const;
  DiscreteModel Discrete(double dt) const;
};

/// Random walk (Wiener process): x' = w, Qc = q. Nonstationary: E[x(t1)x(t2)] =
/// sigma0^2 + q min(t1, t2). Phi = 1, Qd = q dt (Table 4.5 row 1). States: {"x"}.
struct RandomWalk {
  double q = 0.0;       ///< driving PSD, > 0 (for a gyro angle: ARW^2, see units.hpp)
  double sigma0 = 0.0;  ///< initial sigma, >= 0
  bool IsValid(std::string* error) const;
  LinearModel Model(const std::string& block_name) const;
  std::optional<double> SteadyVariance() const { return std::nullopt; }
  std::optional<Matrix> StationaryCovariance() const { return std::nullopt; }
  Matrix InitialCovariance() const;
  DiscreteModel Discrete(double dt) const;
};

/// Random ramp / integrated random walk: x1' = x2, x2' = w, Qc = q (q = 0: the classical
/// random ramp, a line of random slope). Phi = [[1, dt], [0, 1]],
/// Qd = q [[dt^3/3, dt^2/2], [dt^2/2, dt]] (Table 4.5 row 3 with the correction of
/// `docs/references.md#corrections`).
/// Nonstationary. States: {"x", "rate"}.
struct RandomRamp {
  double q = 0.0;                          ///< PSD driving the rate, >= 0
  double sigma0 = 0.0;                     ///< initial sigma of x, >= 0
  double sigma_rate0 = 0.0;                ///< initial sigma of the rate, >= 0
  bool IsValid(std::string* error) const;  ///< also false when q, sigma0, sigma_rate0 are all 0
  LinearModel Model(const std::string& block_name) const;
  std::optional<double> SteadyVariance() const { return std::nullopt; }
  std::optional<Matrix> StationaryCovariance() const { return std::nullopt; }
  Matrix InitialCovariance() const;
  DiscreteModel Discrete(double dt) const;
};

/// Triple integrator (Table 4.5 row 4): x1' = x2, x2' = x3, x3' = w, Qc = q.
/// Phi = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]],
/// Qd = q [[dt^5/20, dt^4/8, dt^3/6], [dt^4/8, dt^3/3, dt^2/2], [dt^3/6, dt^2/2, dt]].
/// Nonstationary. States: {"x", "rate", "accel"}.
struct TripleIntegrator {
  double q = 0.0;       ///< PSD driving the third state, > 0
  double sigma0 = 0.0;  ///< initial sigmas, >= 0
  double sigma_rate0 = 0.0;
  double sigma_accel0 = 0.0;
  bool IsValid(std::string* error) const;
  LinearModel Model(const std::string& block_name) const;
  std::optional<double> SteadyVariance() const { return std::nullopt; }
  std::optional<Matrix> StationaryCovariance() const { return std::nullopt; }
  Matrix InitialCovariance() const;
  DiscreteModel Discrete(double dt) const;
};

/// First-order Gauss–Markov (exponentially correlated) process, beta = 1/tau:
/// x' = -beta x + w, Qc = 2 sigma^2 beta;
/// \f$\psi = \sigma^2 e^{-\beta|\tau|}\f$, \f$\Psi = 2\sigma^2\beta/(\omega^2 + \beta^2)\f$
/// (Table 4.2). Phi = e^{-beta dt}, Qd = sigma^2 (1 - e^{-2 beta dt}) (Example 4.4, Table 4.5
/// row 2). States: {"x"}.
struct FirstOrderGaussMarkov {
  double sigma = 0.0;  ///< steady-state sigma, > 0
  double tau = 0.0;    ///< correlation time, > 0
  bool IsValid(std::string* error) const;
  LinearModel Model(const std::string& block_name) const;
  double Autocorrelation(double lag) const;
  double Psd(double omega) const;
  std::optional<double> SteadyVariance() const;
  std::optional<Matrix> StationaryCovariance() const;
  Matrix InitialCovariance() const;
  DiscreteModel Discrete(double dt) const;
  double Qc() const;  ///< 2 sigma^2 / tau
};

/// Second-order Gauss–Markov / damped harmonic oscillator, the general form of Example 4.2:
/// \f$ H(s) = (a s + b)/(s^2 + 2\zeta\omega_n s + \omega_n^2) \f$ driven by white noise of PSD q.
/// Realization (Example 4.2): F = [[0, 1], [-w_n^2, -2 zeta w_n]], G = [a, b - 2 a zeta w_n]',
/// H = [1, 0].
/// \f$\Psi(\omega) = q (a^2\omega^2 + b^2)/(\omega^4 + 2\omega_n^2(2\zeta^2-1)\omega^2 +
/// \omega_n^4)\f$ (corrected form, `docs/references.md#corrections`), steady variance \f$q
/// (a^2\omega_n^2 + b^2)/(4\zeta\omega_n^3)\f$
/// (zeta > 0). zeta = 0 (undamped, driven) is allowed: nonstationary, Discrete() still exact.
/// Discrete(): Phi in closed form for every damping (under, critical, over); Qd from the closed
/// form of the integrand (a power series, then exact doubling Qd(2h) = Qd(h) + Phi Qd Phi'),
/// accurate to rounding for every damping. States: {"x1", "x2"} (x1 the process value).
struct SecondOrderGaussMarkov {
  double omega_n = 0.0;  ///< natural frequency, > 0
  double zeta = 0.0;     ///< damping ratio, >= 0
  double q = 0.0;        ///< driving PSD, > 0
  double a = 0.0;        ///< numerator s coefficient
  double b = 1.0;        ///< numerator constant (a and b not both 0)

  /// a = 0, b = 1 and q chosen for a steady sigma: q = 4 zeta w_n^3 sigma^2 (zeta > 0).
  /// zeta = 1/sqrt(2) gives the classical second-order Gauss–Markov process
  /// Psi = 2 sqrt(2) w_n^3 sigma^2/(w^4 + w_n^4).
  static SecondOrderGaussMarkov FromSigma(double sigma, double omega_n, double zeta);
  /// The harmonic resonator of Examples 4.9/4.10: F = [[0, 1], [-(w_r^2 + 1/tau_d^2),
  /// -2/tau_d]], Q = diag(0, q): w_n^2 = w_r^2 + 1/tau_d^2, zeta w_n = 1/tau_d, a = 0, b = 1.
  static SecondOrderGaussMarkov FromResonator(double omega_r, double tau_d, double q);

  bool IsValid(std::string* error) const;
  LinearModel Model(const std::string& block_name) const;
  double Autocorrelation(double lag) const;  ///< H e^{F|lag|} P H' (needs zeta > 0)
  double Psd(double omega) const;
  std::optional<double> SteadyVariance() const;  ///< nullopt for zeta = 0
  std::optional<Matrix> StationaryCovariance() const;
  Matrix InitialCovariance() const;  ///< stationary P; zeros for zeta = 0
  DiscreteModel Discrete(double dt) const;
};

/// Undamped sinusoid of random amplitude and phase (Table 4.1): y = A sin(w0 t + theta),
/// \f$\psi = \sigma^2\cos(\omega_0\tau)\f$, \f$\Psi = \pi\sigma^2[\delta(\omega-\omega_0) +
/// \delta(\omega+\omega_0)]\f$ (corrected form, `docs/references.md#corrections`). Noise-free: F =
/// [[0, 1], [-w0^2, 0]], G 2 x 0,
/// ensemble covariance diag(sigma^2, w0^2 sigma^2).
/// Phi = [[cos, sin/w0], [-w0 sin, cos]] (w0 dt), Qd = 0. States: {"x", "rate"}.
struct Sinusoid {
  double sigma = 0.0;   ///< rms value (amplitude / sqrt 2), > 0
  double omega0 = 0.0;  ///< rad/s, > 0
  bool IsValid(std::string* error) const;
  LinearModel Model(const std::string& block_name) const;
  double Autocorrelation(double lag) const;
  double Psd(double omega) const;  ///< +inf at +-omega0, 0 elsewhere
  std::optional<double> SteadyVariance() const;
  std::optional<Matrix> StationaryCovariance() const;
  Matrix InitialCovariance() const;
  DiscreteModel Discrete(double dt) const;
};

/// Discrete-time autoregressive process AR(n) (eq. 4.75):
/// \f$ y_k = \sum_{i=1}^n \phi_i y_{k-i} + w_k \f$, \f$ E[w_k^2] = \sigma_w^2 \f$.
/// Companion form x_k = [y_k, y_{k-1}, ..., y_{k-n+1}]': Phi has first row (phi_1 .. phi_n)
/// and ones on the subdiagonal, Qd = sigma_w^2 e_1 e_1'. Time is in samples; the PSD of the
/// discrete process is \f$\Psi(\omega) = \sigma_w^2/|1 - \sum_i \phi_i e^{-j\omega i}|^2\f$
/// for omega in rad/sample, with \f$\psi(k) = \frac{1}{2\pi}\int_{-\pi}^{\pi}
/// \Psi(\omega)e^{j\omega k}d\omega\f$. It has no continuous Model() (covprop::InputError
/// from the generic ToLinearModel()).
struct AutoRegressive {
  std::vector<double> coefficients;  ///< phi_1 .. phi_n, n >= 1, finite
  double sigma_w = 0.0;              ///< sigma of the driving white sequence, > 0
  bool IsValid(std::string* error) const;
  /// True when every root of z^n - phi_1 z^{n-1} - ... - phi_n lies inside the unit circle
  /// (by more than 64 n eps: a root within rounding of |z| = 1 counts as non-stationary).
  bool IsStationary() const;
  DiscreteModel Discrete() const;  ///< the companion form (no dt: one step is one sample)
  /// Solves P = Phi P Phi' + Qd with covprop's discrete Lyapunov solver; nullopt when the
  /// process is not stationary.
  std::optional<Matrix> StationaryCovariance() const;
  std::optional<double> SteadyVariance() const;
  /// psi(k) = E[y_j y_{j+k}] for integer lag k (any sign): the stationary covariance and
  /// Phi^|k|. Throws covprop::InputError when not stationary.
  double Autocorrelation(long lag) const;
  double Psd(double omega) const;  ///< rad/sample; throws covprop::InputError when not stationary
};

/// Dryden turbulence, one axis, first-order form (Problem 4.4 gives it for all three axes;
/// MIL-F-8785C for the longitudinal axis): a first-order Gauss–Markov process with
/// tau = L/V: \f$\Psi(\omega) = 2\sigma^2 (L/V)/(1 + (L\omega/V)^2)\f$ in the seed's two-sided
/// convention (= pi times the one-sided MIL form \f$\sigma^2 (2L/\pi V)/(1+(L\omega/V)^2)\f$).
/// Model, Discrete: those of FirstOrderGaussMarkov{sigma, L/V}. States: {"x"}.
struct DrydenFirstOrder {
  double sigma = 0.0;         ///< turbulence intensity (m/s), > 0
  double length_scale = 0.0;  ///< L (m), > 0
  double airspeed = 0.0;      ///< V (m/s), > 0
  bool IsValid(std::string* error) const;
  FirstOrderGaussMarkov AsGaussMarkov() const;
  LinearModel Model(const std::string& block_name) const;
  double Autocorrelation(double lag) const;
  double Psd(double omega) const;  ///< seed convention (two-sided, variance = int / 2 pi)
  /// The one-sided MIL-F-8785C / Problem 4.4 form as printed, sigma^2 (2L/pi V)/(1 + (L w/V)^2)
  /// = Psd / pi, whose integral over omega in [0, inf) is sigma^2.
  double OneSidedPsd(double omega) const;
  std::optional<double> SteadyVariance() const;
  std::optional<Matrix> StationaryCovariance() const;
  Matrix InitialCovariance() const;
  DiscreteModel Discrete(double dt) const;
};

/// Dryden turbulence, standard second-order vertical/lateral form (corrected,
/// `docs/references.md#corrections`; MIL-F-8785C),
/// in the seed's two-sided convention, tau = L/V:
/// \f$\Psi(\omega) = \sigma^2\tau(1 + 3\tau^2\omega^2)/(1 + \tau^2\omega^2)^2\f$
/// (= pi times the one-sided \f$\sigma^2 (L/\pi V)(1 + 3(L\omega/V)^2)/(1 + (L\omega/V)^2)^2\f$,
/// both integrating to sigma^2). Filter \f$\sigma\sqrt{\tau}(1 + \sqrt3\tau s)/(1 + \tau s)^2\f$
/// on unit white noise = SecondOrderGaussMarkov{w_n = 1/tau, zeta = 1, q = 1,
/// a = sqrt(3 tau) sigma / tau, b = sqrt(tau) sigma / tau^2};
/// \f$\psi(\tau') = \sigma^2 (1 - |\tau'|/(2\tau)) e^{-|\tau'|/\tau}\f$. States: {"x1", "x2"}.
struct DrydenSecondOrder {
  double sigma = 0.0;         ///< turbulence intensity (m/s), > 0
  double length_scale = 0.0;  ///< L (m), > 0
  double airspeed = 0.0;      ///< V (m/s), > 0
  bool IsValid(std::string* error) const;
  SecondOrderGaussMarkov AsSecondOrder() const;
  LinearModel Model(const std::string& block_name) const;
  double Autocorrelation(double lag) const;
  double Psd(double omega) const;  ///< seed convention (two-sided, variance = int / 2 pi)
  /// The one-sided MIL-F-8785C form sigma^2 (L/pi V)(1 + 3(L w/V)^2)/(1 + (L w/V)^2)^2
  /// = Psd / pi, whose integral over omega in [0, inf) is sigma^2.
  double OneSidedPsd(double omega) const;
  std::optional<double> SteadyVariance() const;
  std::optional<Matrix> StationaryCovariance() const;
  Matrix InitialCovariance() const;
  DiscreteModel Discrete(double dt) const;
};

/// Any filter of the library.
using ShapingFilter = std::variant<WhiteNoise, RandomConstant, RandomWalk, RandomRamp,
                                   TripleIntegrator, FirstOrderGaussMarkov, SecondOrderGaussMarkov,
                                   Sinusoid, AutoRegressive, DrydenFirstOrder, DrydenSecondOrder>;

/// Scalar parameters by key, and list parameters by key (only "coefficients" of "ar").
using ShapingParameters = std::map<std::string, double>;
using ShapingListParameters = std::map<std::string, std::vector<double>>;

/// Builds a filter from a type name and its parameters (what a YAML model file holds).
/// Type names and keys (required unless a default is given):
///  - "white_noise": q
///  - "random_constant": sigma
///  - "random_walk": q; sigma0 = 0
///  - "random_ramp": q = 0, sigma0 = 0, sigma_rate0 = 0 (not all zero)
///  - "triple_integrator": q; sigma0 = 0, sigma_rate0 = 0, sigma_accel0 = 0
///  - "gauss_markov" (alias "first_order_gauss_markov"): sigma, tau
///  - "second_order_gauss_markov": omega_n, zeta, and exactly one of q or sigma
///    (sigma: FromSigma, then a = 0, b = 1); with q also a = 0, b = 1
///  - "damped_oscillator" (Examples 4.9/4.10 resonator): omega_r, tau_d, q
///  - "sinusoid": sigma, omega0
///  - "ar": list coefficients; sigma_w
///  - "dryden_longitudinal", "dryden_vertical_first_order", "dryden_lateral_first_order"
///    (DrydenFirstOrder), "dryden_vertical", "dryden_lateral" (DrydenSecondOrder), and the
///    axis-free "dryden_first_order", "dryden_second_order" that TypeName() reports:
///    sigma, length_scale, airspeed
/// Throws covprop::InputError naming the type or key: unknown type, unknown key, missing
/// key, a list given where a scalar is expected (or vice versa), a non-finite value, and
/// invalid parameters (IsValid's reason).
ShapingFilter MakeShapingFilter(const std::string& type, const ShapingParameters& parameters,
                                const ShapingListParameters& lists = {});

/// Every type name MakeShapingFilter() accepts, in the order listed above.
std::vector<std::string> ShapingFilterTypeNames();
/// Required and optional keys of a type (for help texts and the YAML loader); throws
/// covprop::InputError for an unknown type.
std::vector<std::string> ShapingFilterRequiredKeys(const std::string& type);
std::vector<std::string> ShapingFilterOptionalKeys(const std::string& type);

/// The canonical type name of a filter ("gauss_markov", "dryden_vertical" is reported as
/// "dryden_second_order" since the struct does not record the axis, ...); MakeShapingFilter()
/// accepts every name this returns.
std::string TypeName(const ShapingFilter& filter);
bool IsValid(const ShapingFilter& filter, std::string* error);
/// False for random walk, random ramp, triple integrator, undamped driven second order and
/// non-stationary AR.
bool IsStationary(const ShapingFilter& filter);
/// True only for AutoRegressive.
bool IsDiscreteTime(const ShapingFilter& filter);
/// The continuous model; covprop::InputError for AutoRegressive (discrete-time).
LinearModel ToLinearModel(const ShapingFilter& filter, const std::string& block_name);
/// psi(tau); covprop::InputError for nonstationary filters; AR: tau must be an integer lag.
double Autocorrelation(const ShapingFilter& filter, double tau);
/// Psi(omega); covprop::InputError for nonstationary filters; AR: omega in rad/sample.
double PowerSpectralDensity(const ShapingFilter& filter, double omega);
std::optional<double> SteadyVariance(const ShapingFilter& filter);
std::optional<Matrix> StationaryCovariance(const ShapingFilter& filter);
/// Stationary covariance where it exists, else the initial sigmas squared; 0 x 0 for white
/// noise.
Matrix InitialCovariance(const ShapingFilter& filter);
/// The exact closed form at step dt (> 0, finite); std::nullopt for white noise (no state).
/// AutoRegressive returns its companion form whatever dt.
std::optional<DiscreteModel> ExactDiscretization(const ShapingFilter& filter, double dt);

}  // namespace covprop
