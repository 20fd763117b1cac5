/// \file
/// YAML model files (schema: docs/model-files.md): the top level of a file and the public entry
/// points. The pieces, each private to models/src (yaml-cpp stays inside the loader):
///  - model_file_reader.{hpp,cpp}, model_file_units.cpp: one-line FILE:LINE messages and the
///    MapReader (typed, validated values, unit suffixes, unknown keys);
///  - model_file_blocks.{hpp,cpp} and model_file_{custom,filter,imu,ins,clock}.cpp: one
///    builder per block type, turning its mapping into a BlockPart;
///  - model_file_assembler.{hpp,cpp}, model_file_connections.cpp: stacking the parts, then the
///    INS-to-sensor links, couplings and outputs; model_file_measurements.cpp: the
///    `measurements:` section.

#include "covprop/models/model_file.hpp"

#include <fstream>
#include <functional>
#include <sstream>

#include "model_file_assembler.hpp"

namespace covprop {
namespace {

using namespace model_file_internal;

/// Runs `each` on every mapping of the list `key` (named `key[k]` in messages).
void ForEachEntry(MapReader& top, const std::string& key,
                  const std::function<void(MapReader&)>& each, bool required) {
  if (!top.Has(key)) {
    if (required) top.Get(key);  // reports it missing
    return;
  }
  const YAML::Node list = top.Get(key);
  if (!list.IsSequence())
    top.FailNode(list, key, std::string("expected a list, got ") + KindOf(list));
  if (required && list.size() == 0) top.FailNode(list, key, "the list is empty");
  for (size_t k = 0; k < list.size(); ++k) {
    MapReader r(top.file(), list[k], key + "[" + std::to_string(k + 1) + "]");
    each(r);
  }
}

LoadedModel Load(const YAML::Node& root, const std::string& file) {
  if (!root.IsDefined() || root.IsNull())
    throw OneLineInputError(file, 1, "key 'name': the file is empty");
  MapReader top(file, root, "");
  Assembler a(file);
  LoadedModel& out = a.out();
  out.name = top.String("name");
  if (!ValidName(out.name)) top.Fail("name", "'" + out.name + "' is not a valid name");
  out.description = top.String("description", "");
  const std::string time = top.String("time", "continuous");
  if (time != "continuous" && time != "discrete")
    top.Fail("time", "must be continuous or discrete, got '" + time + "'");
  out.discrete = time == "discrete";
  if (top.Has("dt")) out.default_dt = top.Positive("dt");
  if (top.Has("duration")) out.default_duration = top.Positive("duration");
  ForEachEntry(top, "blocks", [&a](MapReader& r) { a.Block(r); }, true);
  a.Links();
  ForEachEntry(top, "couplings", [&a](MapReader& r) { a.Coupling(r); }, false);
  ForEachEntry(top, "outputs", [&a](MapReader& r) { a.Output(r); }, false);
  ForEachEntry(top, "measurements", [&a](MapReader& r) { a.Measurement(r); }, false);
  top.Finish("a model takes name, description, time, dt, duration, blocks, couplings, outputs, "
             "measurements");
  a.FinishModel(top.LineOfKey("blocks"));
  return std::move(out);
}

}  // namespace

LoadedModel LoadModelString(const std::string& text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw OneLineInputError(source_name, LineOf(e.mark), "YAML syntax error: " + e.msg);
  }
  try {
    return Load(root, source_name);
  } catch (const YAML::Exception& e) {
    // A yaml-cpp failure the readers did not anticipate: still one line with the place.
    throw OneLineInputError(source_name, LineOf(e.mark), "YAML error: " + e.msg);
  } catch (const InputError& e) {
    if (!e.file().empty()) throw;
    // The library rejected the model as given (an unknown state in a coupling, a non-stationary
    // AR block asked for its stationary covariance, found by the fuzzer): name the file.
    throw OneLineInputError(source_name, 0, std::string("model: ") + e.what());
  }
}

LoadedModel LoadModelFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw OneLineInputError(path, 0, "cannot open the model file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw OneLineInputError(path, 0, "cannot read the model file");
  return LoadModelString(text.str(), path);
}

std::vector<std::string> ModelFileBlockTypes() {
  std::vector<std::string> types;
  for (const auto& entry : Builders()) types.push_back(entry.first);
  return types;
}

}  // namespace covprop
