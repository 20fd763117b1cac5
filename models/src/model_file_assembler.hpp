#pragma once
/// \file
/// The Assembler of the model-file loader: stacks the blocks' parts into one model
/// (model_file_assembler.cpp), then links INS blocks to their sensor blocks (eq. 4.81 with the
/// sensitivity matrices), adds couplings (eq. 4.81) and model-level outputs (eq. 4.87)
/// (model_file_connections.cpp). Private to models/src.

#include <set>
#include <string>
#include <utility>
#include <vector>

#include "covprop/models/model_file.hpp"
#include "model_file_blocks.hpp"

namespace covprop::model_file_internal {

/// Where a block landed: its states [offset, offset + size) and outputs
/// [out_offset, out_offset + out_size) in the model.
struct Placed {
  std::string name, type;
  Eigen::Index offset = 0, size = 0, out_offset = 0, out_size = 0;
  double white_noise_psd = 0.0;
};

/// Keeps the outputs `rows` of a model, in that order: rows of H, the submatrix of R, the names
/// and `output_units`.
void KeepOutputs(const std::vector<Eigen::Index>& rows, LinearModel* model,
                 std::vector<std::string>* output_units);

class Assembler {
 public:
  explicit Assembler(std::string file);

  LoadedModel& out() { return out_; }

  /// One `blocks:` entry: built by its type's builder and appended.
  void Block(MapReader& r);
  /// Every ins block's sensor links (after all blocks); drops the linked sensors' outputs.
  void Links();
  /// One `couplings:` entry.
  void Coupling(MapReader& r);
  /// One `outputs:` entry.
  void Output(MapReader& r);
  /// One `measurements:` entry (model_file_measurements.cpp).
  void Measurement(MapReader& r);
  /// Validates the whole model; `line` is that of `blocks:`.
  void FinishModel(long line);

 private:
  void SelectOutputs(MapReader& r, BlockPart* part);
  void InitialCovariance(MapReader& r, BlockPart* part);
  void Append(const std::string& block, const std::string& type, BlockPart& part, long line);
  void AppendNoises(const Matrix& Gw, const Matrix& Qw, const std::vector<std::string>& names);
  void DropSensorOutputs();
  const Placed& Sensor(const std::string& name, const std::string& type,
                       const InsLink::Imu& imu);
  const Placed& BlockNamed(MapReader& r, const std::string& key);
  Eigen::Index StateIndex(MapReader& r, const std::string& key);
  Eigen::Index OutputRow(MapReader& r, const std::string& key, const std::string& name);
  MeasurementRow MeasurementRowOf(MapReader& r, double* white);

  std::string file_;
  LoadedModel out_;
  std::vector<Placed> placed_;
  std::vector<std::pair<size_t, InsLink>> ins_links_;
  std::set<std::string> drop_outputs_, linked_;
};

}  // namespace covprop::model_file_internal
