#pragma once
/// \file
/// YAML model files: a navigation engineer's description of a linear stochastic model (shaping
/// filters, IMU error models, the INS error model, a GNSS clock, explicit custom blocks, the
/// couplings between them) turned into one covprop::LinearModel plus an initial covariance.
///
/// The schema is documented in docs/model-files.md (one complete example per block type). In
/// short:
///
///     name: ins69
///     description: ...            # optional
///     dt: 1.0                     # optional default sampling interval [s]
///     blocks:
///       - name: accel             # state names are accel.<local name>
///         type: accelerometer     # a shaping-filter type, accelerometer, gyroscope, ins,
///         ...                     # gnss_clock or custom; then the type's parameters
///     couplings:                  # optional F entries between blocks (eq. 4.81)
///       - {from: accel.b_A.x, to: nav.v.N, gain: 1.0}
///     measurements:               # optional (covprop/models/measurements.hpp)
///       - {name: gnss, kind: position_fix, sigma_horizontal: 3, sigma_vertical: 5, period: 1}
///
/// Every problem in a file (YAML syntax, an unknown key, a missing field, a wrong type, a
/// negative variance, a non-positive correlation time, an unknown block type, a dimension clash,
/// a duplicate name, a non-finite number) is reported as covprop::InputError with the one-line
/// message `FILE:LINE: key 'x': problem`. The loader never returns a half-valid model.

#include <optional>
#include <string>
#include <vector>

#include "covprop/core/types.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/models/measurements.hpp"

namespace covprop {

/// One `blocks:` entry of a model file as it landed in the model's state vector: it is the
/// StateLayout block of the same name, states [offset, offset + size), noises (columns of G)
/// [noise_offset, noise_offset + num_noises). An `ins` block's sensor white noises
/// (`<accel>.vrw.*`, `<gyro>.arw.*`) are appended after every block's own noises.
struct ModelFileBlock {
  std::string name;          ///< the block's `name:` (prefix of its state names)
  std::string type;          ///< the block's `type:` as written (e.g. "gauss_markov1")
  Eigen::Index offset = 0;   ///< index of its first state in the model
  Eigen::Index size = 0;     ///< number of states it contributes
  Eigen::Index noise_offset = 0;  ///< index of its first noise (column of G)
  Eigen::Index num_noises = 0;    ///< number of noises it contributes
  long line = 0;             ///< line of the block in the file (1-based), for messages
};

/// A model file after loading and validation.
struct LoadedModel {
  std::string name;            ///< `name:` of the model
  std::string description;     ///< `description:` (empty when absent)
  std::string source;          ///< the file path (or the name given to LoadModelString)
  /// `time: discrete` in the file: the model is then x_{k+1} = F x_k + G w_k with
  /// E[w_k w_k^T] = Qc (F holds Phi, Qc holds Q_d per step; only `custom` blocks are allowed).
  /// False (the default, `time: continuous`) for dx/dt = F x + G w.
  bool discrete = false;
  /// `dt:` [s], the default sampling interval of the model; absent when not given.
  std::optional<double> default_dt;
  /// `duration:` [s], a suggested analysis horizon (e.g. for `covprop analyze`); absent when
  /// not given.
  std::optional<double> default_duration;

  LinearModel model;           ///< F, G, Qc, H, R with state, noise and output names
  Matrix P0;                   ///< n x n initial covariance (symmetric PSD)
  std::vector<ModelFileBlock> blocks;   ///< the file's blocks in state order
  /// Unit of each state ("m", "m/s", "rad", "m/s^2", ...), empty where unknown; size n.
  std::vector<std::string> state_units;
  /// Unit of each output, empty where unknown; size p.
  std::vector<std::string> output_units;
  /// The `measurements:` entries in file order (docs/model-files.md#measurements); empty when
  /// the file has none.
  std::vector<MeasurementSpec> measurements;

  Eigen::Index num_states() const { return model.num_states(); }
};

/// Loads and validates the YAML model file at `path`. Throws covprop::InputError
/// ("FILE:LINE: key 'x': problem", one line) for any bad input, including an unreadable file.
LoadedModel LoadModelFile(const std::string& path);

/// As LoadModelFile() for YAML text in memory; `source_name` stands for the file name in
/// messages and in LoadedModel::source.
LoadedModel LoadModelString(const std::string& text,
                            const std::string& source_name = "<model>");

/// The block types a model file accepts, sorted (for messages and documentation).
std::vector<std::string> ModelFileBlockTypes();

}  // namespace covprop
