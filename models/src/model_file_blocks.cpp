/// \file
/// The registry of block types and what the builders share.

#include <cctype>

#include "covprop/models/shaping_filters.hpp"
#include "model_file_blocks.hpp"

namespace covprop::model_file_internal {
namespace {

std::string StripPrefix(const std::string& name, const std::string& prefix) {
  const std::string p = prefix + ".";
  return name.compare(0, p.size(), p) == 0 ? name.substr(p.size()) : name;
}

}  // namespace

/// A library model (names with the block prefix) as a part.
BlockPart PartFromModel(const LinearModel& model, const Matrix& P0, const std::string& block) {
  BlockPart part;
  for (Eigen::Index i = 0; i < model.states.size(); ++i)
    part.local_names.push_back(StripPrefix(model.states.name(i), block));
  part.model = model;
  part.model.states = StateLayout();
  for (std::string& w : part.model.noise_names) w = StripPrefix(w, block);
  for (std::string& z : part.model.output_names) z = StripPrefix(z, block);
  part.P0 = P0;
  part.units.assign(part.local_names.size(), "");
  part.output_units.assign(part.model.output_names.size(), "");
  return part;
}

const std::map<std::string, BlockBuilder>& Builders() {
  static const std::map<std::string, BlockBuilder> builders = [] {
    std::map<std::string, BlockBuilder> b;
    b["custom"] = BuildCustom;
    b["accelerometer"] = BuildAccelerometer;
    b["gyroscope"] = BuildGyroscope;
    b["ins"] = BuildIns;
    b["gnss_clock"] = BuildClock;
    for (const std::string& type : ShapingFilterTypeNames())
      b[type] = [type](MapReader& r, const BlockContext& ctx) { return BuildFilter(type, r, ctx); };
    return b;
  }();
  return builders;
}

std::string JoinTypes() {
  std::string s;
  for (const auto& entry : Builders()) s += (s.empty() ? "" : ", ") + entry.first;
  return s;
}

bool ValidName(const std::string& s) {
  if (s.empty() || s.front() == '.' || s.back() == '.' || s.find("..") != std::string::npos)
    return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      return false;
  return true;
}

}  // namespace covprop::model_file_internal
