#pragma once
/// \file
/// Inertial sensor error models (seed Examples 4.5 and 4.6, in SI units, layout of
/// docs/imu-ins-models.md): the 12-state accelerometer model and the 48-state gyroscope model,
/// each parameter group a random constant, random walk, first-order Gauss–Markov or random ramp,
/// and the sensitivity matrices that map the parameters onto the acceleration error
/// \f$\Delta\f$ and the drift \f$\varepsilon\f$.
///
/// Accelerometer (sensor axes, \f$\beta\f$ the specific force in m/s²):
/// \f[ \Delta = b_A + h_A\beta + \mathrm{diag}(\beta_1^2,\beta_2^2,\beta_3^2)\,k_A,\quad
///     h_A = \begin{bmatrix} S_1 & \delta_{12} & \delta_{13}\\ 0 & S_2 & \delta_{23}
///     \\ 0 & 0 & S_3\end{bmatrix}. \f]
/// State order (12): b_A.x b_A.y b_A.z h_A.S1 h_A.d12 h_A.S2 h_A.d13 h_A.d23 h_A.S3 k_A.x k_A.y
/// k_A.z (units m/s², 1 ×6, s²/m ×3).
///
/// Gyroscope (\f$\omega\f$ the angular rate in rad/s, \f$\hat\beta\f$ the gravity direction
/// cosines in sensor axes, \f$\hat\beta^{(2)} = [\hat\beta_1^2, \hat\beta_2^2, \hat\beta_3^2,
/// \hat\beta_1\hat\beta_2, \hat\beta_1\hat\beta_3, \hat\beta_2\hat\beta_3]^T\f$):
/// \f[ \varepsilon = b_g + h_g\omega + U_g\hat\beta + K_g\hat\beta^{(2)}
///     + \mathrm{diag}|\omega|\,T_g
///     + t\,b_{gt} + t\,\mathrm{diag}(U_{gt})\hat\beta. \f]
/// State order (48, `docs/references.md#corrections` block sizes 3+9+9+18+3+3+3): b_g.{x,y,z}
/// (rad/s);
/// h_g.{xx,xy,xz,yx,yy,yz,zx,zy,zz} (row-major, 1); U_g.{xx,...,zz} (row-major, rad/s);
/// K_g.{x,y,z}.{xx,yy,zz,xy,xz,yz} (row i of K_g, rad/s); T_g.{x,y,z} (1); b_gt.{x,y,z} (rad/s²);
/// U_gt.{x,y,z} (rad/s², the trends of the diagonal of U_g).
///
/// Trends: the dynamic model keeps F time-invariant by treating b_gt as the rate of b_g and
/// U_gt.i as the rate of U_g.ii (random ramps: d b_g/dt = b_gt, d U_g.ii/dt = U_gt.i), which is
/// the explicit-t formula with t measured from the start. GyroSensitivity() offers the explicit
/// form at a time t (t = 0 gives the matrix the dynamic model uses).
///
/// A group configured as kRandomRamp gets one extra rate state per parameter, appended after
/// the 12 (48) parameter states in parameter order, named `<parameter>.rate` (e.g.
/// `b_A.x.rate`), so that the first 12 (48) states always are the parameters.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "covprop/core/types.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/models/units.hpp"  // datasheet figures -> SI (covprop::units)

namespace covprop {

/// A model together with the initial covariance of its states (P0 is n x n, symmetric PSD).
struct ErrorModel {
  LinearModel model;
  Matrix P0;
};

/// How one parameter group evolves in time (every parameter of the group alike, independent).
enum class ParameterProcessKind {
  kRandomConstant,  ///< \f$\dot x = 0\f$, P0 = sigma0²
  kRandomWalk,      ///< \f$\dot x = w\f$, \f$Q_c = q\f$ (unit²/s), P0 = sigma0²
  kGaussMarkov,     ///< \f$\dot x = -x/\tau + w\f$, \f$Q_c = 2\sigma^2/\tau\f$, P0 = sigma0²
  kRandomRamp,      ///< \f$\dot x = r,\ \dot r = w\f$, \f$Q_c = q\f$ (unit²/s³),
                    ///< P0 = diag(sigma0², sigma0_rate²)
};

const char* ToString(ParameterProcessKind kind);  ///< "random_constant", "random_walk", ...
/// Parses "random_constant", "random_walk", "gauss_markov", "random_ramp"; false otherwise.
bool FromString(const std::string& text, ParameterProcessKind* kind);

/// The configuration of one parameter group. Defaults: a random constant with sigma0 = 0 (a
/// perfectly known parameter).
struct ParameterProcess {
  ParameterProcessKind kind = ParameterProcessKind::kRandomConstant;
  double sigma0 = 0.0;       ///< initial sigma of each parameter (parameter units)
  double q = 0.0;            ///< random walk: PSD of the value noise; ramp: of the rate noise
  double sigma = 0.0;        ///< Gauss–Markov steady sigma (> 0)
  double tau = 0.0;          ///< Gauss–Markov correlation time, s (> 0)
  double sigma0_rate = 0.0;  ///< ramp: initial sigma of the rate (parameter units / s)

  /// True when the fields used by `kind` are finite, sigmas and q >= 0, and (Gauss–Markov)
  /// sigma > 0 and tau > 0. On false, *error (if not null) gets a one-line reason naming the field.
  bool IsValid(std::string* error) const;
  /// States per parameter: 2 for a ramp, 1 otherwise.
  int StatesPerParameter() const { return kind == ParameterProcessKind::kRandomRamp ? 2 : 1; }

  static ParameterProcess Constant(double sigma0);
  static ParameterProcess RandomWalk(double sigma0, double q);
  /// Starts stationary: sigma0 = sigma.
  static ParameterProcess GaussMarkov(double sigma, double tau);
  static ParameterProcess Ramp(double sigma0, double sigma0_rate, double q);
};

/// Accelerometer error configuration (one ParameterProcess per group; SI units).
struct AccelErrorConfig {
  ParameterProcess bias;          ///< b_A, m/s²
  ParameterProcess scale_factor;  ///< S1, S2, S3 (dimensionless)
  ParameterProcess misalignment;  ///< d12, d13, d23 non-orthogonalities (dimensionless)
  ParameterProcess nonlinearity;  ///< k_A acceleration-squared coefficients, s²/m
  /// White-noise PSD per axis (velocity random walk), m²/s³: (VRW[m/s/√h] / 60)².
  double white_noise_psd = 0.0;
  /// Checks each group and white_noise_psd >= 0; *error (if not null) names the group
  /// ("bias: tau must be finite and > 0").
  bool IsValid(std::string* error) const;
};

/// Gyroscope error configuration (one ParameterProcess per group; SI units).
struct GyroErrorConfig {
  ParameterProcess drift;                 ///< b_g fixed drift, rad/s
  ParameterProcess scale_factor;          ///< diagonal of h_g (dimensionless)
  ParameterProcess misalignment;          ///< off-diagonal of h_g (rad)
  ParameterProcess mass_unbalance;        ///< U_g, rad/s per unit direction cosine
  ParameterProcess compliance;            ///< K_g (g-squared), rad/s
  ParameterProcess torquer_nonlinearity;  ///< T_g (dimensionless)
  ParameterProcess drift_trend;           ///< b_gt, rad/s²
  ParameterProcess unbalance_trend;       ///< U_gt, rad/s²
  /// White-noise PSD per axis (angle random walk), rad²/s: (ARW[deg/√h]·π/180/60)².
  double white_noise_psd = 0.0;
  bool IsValid(std::string* error) const;
};

/// One IMU: its accelerometer triad and gyroscope triad.
struct ImuErrorConfig {
  AccelErrorConfig accel;
  GyroErrorConfig gyro;
  bool IsValid(std::string* error) const;
};

/// Datasheet figures to SI, self-contained (covprop/models/units.hpp has the full set).

inline constexpr int kAccelParameterCount = 12;
inline constexpr int kGyroParameterCount = 48;

/// The 12 local names of the accelerometer parameters, in state order.
std::vector<std::string> AccelParameterNames();
/// The 48 local names of the gyroscope parameters, in state order.
std::vector<std::string> GyroParameterNames();

/// \f$\partial\Delta/\partial x_A\f$ (3 x 12) at specific force beta (sensor axes, m/s²).
/// Exact (Delta is linear in the parameters). Throws covprop::InputError on non-finite input.
Matrix AccelSensitivity(const Eigen::Vector3d& specific_force);

/// \f$\partial\varepsilon/\partial x_g\f$ (3 x 48) at angular rate omega (sensor axes, rad/s)
/// and gravity vector `gravity` (sensor axes; normalized here to the direction cosines
/// \f$\hat\beta\f$), at time t for the explicit trend terms (columns of b_gt and U_gt are
/// t·I and t·diag(\f$\hat\beta\f$)). Throws covprop::InputError for a zero or non-finite
/// gravity vector, non-finite omega or t.
Matrix GyroSensitivity(const Eigen::Vector3d& angular_rate, const Eigen::Vector3d& gravity,
                       double t = 0.0);

/// Accelerometer error model as a LinearModel in one block (default "accel"): 12 parameter
/// states (+ ramp rates), one driving noise per random-walk/Gauss–Markov parameter or ramp rate
/// (named `<block>.<state>`), and 3 outputs `<block>.Delta.{x,y,z}` = AccelSensitivity(beta) x
/// with R = white_noise_psd·I (the VRW part of Delta). P0 from the groups' sigma0.
/// Throws covprop::InputError naming the group when the config is invalid.
ErrorModel BuildAccelErrorModel(const AccelErrorConfig& config,
                                const Eigen::Vector3d& specific_force,
                                const std::string& block_name = "accel");

/// Gyroscope error model in one block (default "gyro"): 48 parameter states (+ ramp rates),
/// F with the trend couplings d b_g/dt = b_gt, d U_g.ii/dt = U_gt.i, driving noises as for the
/// accelerometer, outputs `<block>.eps.{x,y,z}` = GyroSensitivity(omega, gravity, 0) x with
/// R = white_noise_psd·I (the ARW part of epsilon).
ErrorModel BuildGyroErrorModel(const GyroErrorConfig& config, const Eigen::Vector3d& angular_rate,
                               const Eigen::Vector3d& gravity,
                               const std::string& block_name = "gyro");

/// Tactical-grade accelerometer (all random constants unless said): bias 1 mg, scale factor
/// 300 ppm, non-orthogonality 100 µrad, g² nonlinearity 10 µg/g², VRW 0.05 m/s/√h.
AccelErrorConfig TacticalGradeAccelConfig();
/// Tactical-grade gyroscope (random constants unless said): drift 1 deg/h, scale factor
/// 100 ppm, misalignment 100 µrad, mass unbalance 1 deg/h/g, compliance 0.1 deg/h/g², torquer
/// 10 ppm, drift trend 0.1 deg/h per hour, unbalance trend 0.01 deg/h/g per hour,
/// ARW 0.1 deg/√h.
GyroErrorConfig TacticalGradeGyroConfig();

}  // namespace covprop
