#pragma once
/// \file
/// The 9-state local-level (NED) INS error model in the psi-angle form
/// (`docs/references.md#ins-error-model-formulation`, docs/imu-ins-models.md), at an operating
/// point, and the
/// augmented INS model with accelerometer and gyroscope error states (eq. 4.81 form).
///
/// Navigation states (block "nav"): r.N r.E r.D (m), v.N v.E v.D (m/s), psi.N psi.E psi.D (rad).
/// With \f$\Omega\f$ the Earth rate and \f$\rho\f$ the transport rate in NED, \f$f\f$ the
/// specific force in NED, \f$R\f$ the (spherical) radius plus height, \f$g\f$ the gravity there:
/// \f[ \dot{\delta r} = -[\rho\times]\delta r + \delta v \f]
/// \f[ \dot{\delta v} = \tfrac{g}{R}\mathrm{diag}(-1,-1,2)\,\delta r
///     - [(2\Omega+\rho)\times]\delta v
///     + [f\times]\psi + C_b^n\Delta \f]
/// \f[ \dot\psi = -[(\Omega+\rho)\times]\psi - C_b^n\varepsilon \f]
/// At rest (\f$\rho = 0\f$, \f$f = [0,0,-g]^T\f$) this is exactly the notes' model. For a moving
/// vehicle the psi-angle form keeps the transport-rate terms above (and the actual f and
/// \f$C_b^n\f$ at the operating point); it drops the time variation of f, \f$C_b^n\f$,
/// \f$\Omega\f$, \f$\rho\f$ (a trajectory is a sequence of operating points).

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "covprop/core/types.hpp"
#include "covprop/models/imu_error_models.hpp"
#include "covprop/core/linear_model.hpp"

namespace covprop {

inline constexpr double kEarthRate = 7.292115e-5;    ///< rad/s (WGS-84)
inline constexpr double kEarthMeanRadius = 6.371e6;  ///< m
inline constexpr int kNavStateCount = 9;

/// The 9 local names of the navigation error states, in state order.
std::vector<std::string> NavStateNames();

/// Direction cosine matrix \f$C_b^n\f$ (body to NED) of the aerospace z-y-x Euler angles:
/// \f$C_b^n = R_z(\mathrm{yaw}) R_y(\mathrm{pitch}) R_x(\mathrm{roll})\f$ (angles in rad).
Eigen::Matrix3d BodyToNed(double roll, double pitch, double yaw);

/// Cross-product matrix [a×]: CrossProductMatrix(a) b = a × b.
Eigen::Matrix3d CrossProductMatrix(const Eigen::Vector3d& a);

/// Where the error model is linearized.
struct InsOperatingPoint {
  double latitude = 0.0;                                   ///< geodetic latitude, rad (|L| < π/2)
  double height = 0.0;                                     ///< m above the sphere
  Eigen::Vector3d velocity_ned = Eigen::Vector3d::Zero();  ///< m/s
  Eigen::Vector3d attitude = Eigen::Vector3d::Zero();      ///< roll, pitch, yaw, rad
  /// Specific force in body axes, m/s². Empty: the value for unaccelerated motion at the
  /// operating point, \f$f^n = -g^n + (2\Omega+\rho)\times v\f$, rotated to body.
  std::optional<Eigen::Vector3d> specific_force_body;
  /// Angular rate in body axes, rad/s. Empty: \f$C_n^b(\Omega+\rho)\f$ (a vehicle holding
  /// its attitude relative to the local level).
  std::optional<Eigen::Vector3d> angular_rate_body;
};

/// Model options (defaults in brackets).
struct InsModelOptions {
  double earth_radius = kEarthMeanRadius;  ///< spherical Earth radius, m [6.371e6]
  /// Gravity magnitude at the operating point, m/s². <= 0 [default -1]: 9.80665 (R/(R+h))².
  double gravity = -1.0;
  bool transport_rate = true;  ///< keep the rho terms [true]; false: rho = 0 even when moving
  /// Initial sigmas of the navigation states (P0 diagonal), per axis: position m, velocity
  /// m/s, attitude rad [all 0].
  Eigen::Vector3d sigma0_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d sigma0_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d sigma0_attitude = Eigen::Vector3d::Zero();
  /// False (and a one-line reason naming the field in *error, if not null) for a radius that
  /// is not finite and > 0, a non-finite gravity, or a non-finite or negative sigma.
  bool IsValid(std::string* error) const;
};

/// Everything the linearization produced at one operating point.
struct NavDynamics {
  Matrix F_nav;                         ///< 9 x 9
  Matrix F_accel;                       ///< 9 x 12: rows v = C_b^n ∂Δ/∂x_A, other rows 0
  Matrix F_gyro;                        ///< 9 x 48: rows psi = -C_b^n ∂ε/∂x_g, other rows 0
  Eigen::Matrix3d C_bn;                 ///< body to NED
  Eigen::Vector3d earth_rate_ned;       ///< Ω, rad/s
  Eigen::Vector3d transport_rate_ned;   ///< ρ, rad/s
  Eigen::Vector3d specific_force_ned;   ///< f^n, m/s²
  Eigen::Vector3d specific_force_body;  ///< β of the accelerometer model
  Eigen::Vector3d angular_rate_body;    ///< ω of the gyro model
  Eigen::Vector3d gravity_body;         ///< gravity vector in body axes (β̂ direction)
  double gravity = 0.0;                 ///< g at the operating point
  double radius = 0.0;                  ///< R + h
};

/// Linearizes at `op`. Throws covprop::InputError for |latitude| >= π/2 (minus 1e-9), a
/// non-finite field, R + h <= 0, or invalid options ("InsModelOptions: ..."); so do the
/// builders below, which call it.
NavDynamics ComputeNavDynamics(const InsOperatingPoint& op, const InsModelOptions& options = {});

/// The 9-state navigation error model alone (block "nav"), no sensor errors or noises
/// (G is 9 x 0), P0 from the options.
ErrorModel BuildNavErrorModel(const InsOperatingPoint& op, const InsModelOptions& options = {});

/// The augmented INS model: block "nav" (9), then for each IMU its blocks "accel" (12 + ramps)
/// and "gyro" (48 + ramps) — named "imu<k>.accel", "imu<k>.gyro" (k = 1, 2, ...) when there are
/// several. The navigation errors are driven by the mean of the IMUs' errors (an IMU array
/// whose outputs are averaged): each IMU's coupling blocks and white noises carry weight 1/N.
/// Noises: the parameter driving noises of each sensor block, then per IMU `<accel
/// block>.vrw.{x,y,z}` (G rows v: C_b^n/N) and `<gyro block>.arw.{x,y,z}` (G rows psi:
/// -C_b^n/N), Qc = the white_noise_psd of each. No outputs. P0 block-diagonal.
/// Throws covprop::InputError when `imus` is empty or a config is invalid (message names
/// the IMU and the group).
ErrorModel BuildInsErrorModel(const InsOperatingPoint& op, const std::vector<ImuErrorConfig>& imus,
                              const InsModelOptions& options = {});

/// One IMU: the 69-state model (with random constants/walks/Gauss–Markov groups only; ramps add
/// rate states).
ErrorModel BuildInsErrorModel(const InsOperatingPoint& op, const AccelErrorConfig& accel,
                              const GyroErrorConfig& gyro, const InsModelOptions& options = {});

}  // namespace covprop
