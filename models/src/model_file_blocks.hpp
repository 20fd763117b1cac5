#pragma once
/// \file
/// The block builders of the model-file loader: each block type turns its mapping into a
/// BlockPart (a small LinearModel with local names, its P0 and state units), which the
/// Assembler (model_file_assembler.hpp) then stacks. Private to models/src.

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "covprop/core/linear_model.hpp"
#include "covprop/models/ins_error_model.hpp"
#include "model_file_reader.hpp"

namespace covprop::model_file_internal {

/// An `ins` block's request to be driven by sensor blocks (resolved once every block exists).
struct InsLink {
  NavDynamics dynamics;
  /// (accelerometer block, gyroscope block, line) per IMU.
  struct Imu {
    std::string accel, gyro;
    long line = 0;
    std::string key;
  };
  std::vector<Imu> imus;
};

/// What a block builder returns: a model with LOCAL names (states, noises and outputs without
/// the block prefix), its initial covariance and units.
struct BlockPart {
  std::vector<std::string> local_names;
  LinearModel model;  // states unused; noise_names and output_names local
  Matrix P0;
  std::vector<std::string> units;
  std::vector<std::string> output_units;
  std::optional<InsLink> ins;  // only for `ins` blocks
  double white_noise_psd = 0.0;  // accelerometer / gyroscope blocks
};

struct BlockContext {
  std::string name;
  bool discrete = false;
};

using BlockBuilder = std::function<BlockPart(MapReader&, const BlockContext&)>;

/// Every block type by name: the shaping filters and custom, accelerometer, gyroscope, ins,
/// gnss_clock (model_file_blocks.cpp).
const std::map<std::string, BlockBuilder>& Builders();
/// The type names of Builders(), comma separated (for "unknown block type").
std::string JoinTypes();
/// Letters, digits, '_', '-' and inner single dots.
bool ValidName(const std::string& s);

/// A library model (names with the block prefix) as a part.
BlockPart PartFromModel(const LinearModel& model, const Matrix& P0, const std::string& block);

inline Eigen::Vector3d Vec3(const Vector& v) { return Eigen::Vector3d(v(0), v(1), v(2)); }

// The builders, one file each (model_file_<type>.cpp).
BlockPart BuildCustom(MapReader& r, const BlockContext& ctx);
BlockPart BuildFilter(const std::string& type, MapReader& r, const BlockContext& ctx);
BlockPart BuildAccelerometer(MapReader& r, const BlockContext& ctx);
BlockPart BuildGyroscope(MapReader& r, const BlockContext& ctx);
BlockPart BuildIns(MapReader& r, const BlockContext& ctx);
BlockPart BuildClock(MapReader& r, const BlockContext& ctx);

}  // namespace covprop::model_file_internal
