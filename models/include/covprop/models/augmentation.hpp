#pragma once
/// \file
/// State augmentation for coloured noise (seed section 4.5, eqs. 4.81 and 4.87) and free
/// composition of models (several IMUs, extra shaping filters, a GNSS clock), keeping the
/// blocks and names of every part (built on covprop::Stack()).
///
/// A shaping filter is any LinearModel whose outputs are the coloured noise:
/// \f$\dot x_s = F_s x_s + G_s w_s,\ w_1 = H_s x_s + v_s\f$ (\f$v_s\f$ white with PSD
/// \f$R_s\f$, usually 0; a non-zero \f$R_s\f$ is the white part of the noise, e.g. a sensor's
/// random walk next to its bias states).
///
/// Process noise (eq. 4.81), the system \f$\dot x = F x + G w + G_1 w_1\f$:
/// \f[ \begin{bmatrix}\dot x\\ \dot x_s\end{bmatrix} =
///     \begin{bmatrix} F & G_1 H_s\\ 0 & F_s\end{bmatrix}\begin{bmatrix} x\\ x_s\end{bmatrix}
///     + \begin{bmatrix} G & G_1 & 0\\ 0 & 0 & G_s\end{bmatrix}
///       \begin{bmatrix} w\\ v_s\\ w_s\end{bmatrix},\quad
///     Q_c = \mathrm{blkdiag}(Q, R_s, Q_s),\quad H_{aug} = [H\ \ 0],\ R_{aug} = R. \f]
/// The \f$v_s\f$ columns are present only when \f$R_s \ne 0\f$.
///
/// Measurement noise (eq. 4.87), \f$z = H x + E v_1 + v\f$ with \f$v_1 = H_s x_s + v_s\f$:
/// \f[ F_{aug} = \mathrm{blkdiag}(F, F_s),\ G_{aug} = \mathrm{blkdiag}(G, G_s),
///     \ H_{aug} = [H\ \ E H_s],\ R_{aug} = R + E R_s E^T \f]
/// (R: the white part of the system's measurement noise; 0 gives the print's "no input noise").
///
/// In every function the filter's blocks, noises (and, for Stack, outputs) are renamed
/// `prefix.<name>` when a prefix is given; a name clash throws covprop::InputError. Both
/// models are validated first (LinearModel::Validate()); dimension mismatches throw
/// covprop::InputError with the sizes in the message.

#include <string>
#include <vector>

#include "covprop/core/types.hpp"
#include "covprop/models/imu_error_models.hpp"
#include "covprop/core/linear_model.hpp"

namespace covprop {

/// Eq. 4.81 with an explicit input matrix: `input` (n x p, n = system states, p = filter
/// outputs) is \f$G_1\f$. The filter's outputs are consumed (not outputs of the result).
LinearModel AugmentProcessNoise(const LinearModel& system, const Matrix& input,
                                const LinearModel& filter, const std::string& prefix = "");

/// Eq. 4.81 in the print's form: the system noises named in `coloured_noises` (p names, in
/// the order of the filter's p outputs) are coloured; their G columns become \f$G_1\f$ and they
/// leave G and Qc. They must be uncorrelated in Qc with the remaining noises (else throws).
/// Throws covprop::InputError for an unknown noise name or a count that differs from p.
LinearModel AugmentColouredProcessNoise(const LinearModel& system,
                                        const std::vector<std::string>& coloured_noises,
                                        const LinearModel& filter, const std::string& prefix = "");

/// Eq. 4.87 with an explicit map: `output_map` (p_sys x p_s) is E, how the filter's outputs add
/// to the system's outputs.
LinearModel AugmentMeasurementNoise(const LinearModel& system, const Matrix& output_map,
                                    const LinearModel& filter, const std::string& prefix = "");

/// Eq. 4.87 by name: the filter's output i adds to the system output `outputs[i]` (E made of
/// unit entries). Throws covprop::InputError for an unknown output or a count mismatch.
LinearModel AugmentMeasurementNoise(const LinearModel& system,
                                    const std::vector<std::string>& outputs,
                                    const LinearModel& filter, const std::string& prefix = "");

/// The same four operations on models with initial covariances: P0 = blkdiag(P0_sys, P0_s).
ErrorModel AugmentProcessNoise(const ErrorModel& system, const Matrix& input,
                               const ErrorModel& filter, const std::string& prefix = "");
ErrorModel AugmentColouredProcessNoise(const ErrorModel& system,
                                       const std::vector<std::string>& coloured_noises,
                                       const ErrorModel& filter, const std::string& prefix = "");
ErrorModel AugmentMeasurementNoise(const ErrorModel& system, const Matrix& output_map,
                                   const ErrorModel& filter, const std::string& prefix = "");
ErrorModel AugmentMeasurementNoise(const ErrorModel& system,
                                   const std::vector<std::string>& outputs,
                                   const ErrorModel& filter, const std::string& prefix = "");

/// covprop::Stack() of the models and blkdiag of the P0s.
ErrorModel Stack(const ErrorModel& a, const ErrorModel& b, const std::string& prefix = "");

/// Adds `value` to F(row of `to_state`, column of `from_state`) (full state names): a coupling
/// \f$\dot x_{to} \mathrel{+}= value\cdot x_{from}\f$. Throws covprop::InputError for an unknown
/// name, covprop::InputError for a non-finite value.
void AddCoupling(LinearModel* model, const std::string& to_state, const std::string& from_state,
                 double value);

/// Adds the matrix `block` to F(states of block `to_block`, states of block `from_block`)
/// (block names). Throws covprop::InputError for an unknown block, covprop::InputError when
/// `block` is not size(to) x size(from) or has non-finite entries.
void AddBlockCoupling(LinearModel* model, const std::string& to_block,
                      const std::string& from_block, const Matrix& block);

/// GNSS receiver clock (2 states: bias b and drift d in block `block_name`, default "clock"):
/// \f$\dot b = d + w_b,\ \dot d = w_d\f$, \f$Q_c = \mathrm{diag}(q_b, q_d)\f$, one output
/// `<block>.bias` = b (what enters a pseudorange), R = 0.
struct GnssClockConfig {
  double q_bias = 0.0;        ///< PSD of w_b, (unit)²/s (m²/s when the clock is in metres)
  double q_drift = 0.0;       ///< PSD of w_d, (unit/s)²/s
  double sigma0_bias = 0.0;   ///< initial sigma of b (unit)
  double sigma0_drift = 0.0;  ///< initial sigma of d (unit/s)
  /// Finite, all >= 0; else false and *error (if not null) names the field.
  bool IsValid(std::string* error) const;
  /// From the Allan-variance (power-law) coefficients h0 (white frequency) and h_-2 (random-walk
  /// frequency) of the fractional frequency: \f$q_b = s^2 h_0/2,\ q_d = s^2\,2\pi^2 h_{-2}\f$,
  /// s = `scale` (the speed of light 299792458 m/s [default] gives metres; 1 gives seconds).
  /// (The h_-1 flicker term has no finite-state model and is left out.)
  static GnssClockConfig FromAllan(double h0, double h_minus2, double sigma0_bias,
                                   double sigma0_drift, double scale = 299792458.0);
};

/// The clock model. Throws covprop::InputError naming the bad field.
ErrorModel BuildGnssClockModel(const GnssClockConfig& config,
                               const std::string& block_name = "clock");

}  // namespace covprop
