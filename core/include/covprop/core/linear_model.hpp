#pragma once
/// \file
/// A continuous-time linear stochastic model with named states, noises and outputs:
/// \f[ \dot x = F x + G w,\quad E[w(t) w(s)^T] = Q_c\,\delta(t-s),\quad
///     z = H x + v,\quad E[v(t) v(s)^T] = R\,\delta(t-s). \f]
/// (docs/conventions.md conventions.) Every model of covprop (a shaping filter, an IMU error
/// model, the
/// INS error model, an augmented composition, a YAML model file) is one of these. The matrices
/// are dense; the block structure lives in `states` (and the block-sparse kernels detect the
/// zero pattern of F and Phi from it).

#include <string>
#include <vector>

#include "covprop/core/types.hpp"
#include "covprop/core/state_layout.hpp"

namespace covprop {

struct LinearModel {
  StateLayout states;                     ///< n named states in blocks
  Matrix F;                               ///< n x n dynamics
  Matrix G;                               ///< n x m noise input
  Matrix Qc;                              ///< m x m white-noise PSD (symmetric PSD)
  std::vector<std::string> noise_names;   ///< m names (e.g. "gyro.arw.x")
  Matrix H;                               ///< p x n outputs (p may be 0)
  Matrix R;                               ///< p x p output white-noise PSD (zero when absent)
  std::vector<std::string> output_names;  ///< p names

  Eigen::Index num_states() const { return F.rows(); }
  Eigen::Index num_noises() const { return G.cols(); }
  Eigen::Index num_outputs() const { return H.rows(); }

  /// Throws covprop::InputError naming the first problem: dimension clash between F, G, Qc,
  /// H, R and the name lists, a non-finite entry, Qc or R not symmetric, a negative diagonal of
  /// Qc or R.
  void Validate() const;
};

/// Block-diagonal composition: the states, noises and outputs of `b` appended after those of
/// `a`, with no coupling. Block, noise and output names of `b` get `prefix.` (none when empty).
/// Throws covprop::InputError on a name clash.
LinearModel Stack(const LinearModel& a, const LinearModel& b, const std::string& prefix = "");

}  // namespace covprop
