/// \file
/// Shaping-filter blocks: the keys of a filter type read with their units and checks, then
/// MakeShapingFilter() (docs/model-files.md, "Shaping filters").

#include <stdexcept>

#include "covprop/models/shaping_filters.hpp"
#include "model_file_blocks.hpp"

namespace covprop::model_file_internal {
namespace {

/// Keys that are times, frequencies or lengths (must be > 0) and those that are sigmas or PSDs
/// (must be >= 0), checked here so that the message names the key and its line.
bool IsPositiveKey(const std::string& k) {
  return k == "tau" || k == "omega_n" || k == "omega0" || k == "omega_r" || k == "tau_d" ||
         k == "length_scale" || k == "airspeed";
}
bool IsNonNegativeKey(const std::string& k) {
  return k == "q" || k == "sigma" || k == "sigma_w" || k.rfind("sigma0", 0) == 0 ||
         k.rfind("sigma_", 0) == 0 || k == "zeta";
}

}  // namespace

BlockPart BuildFilter(const std::string& type, MapReader& r, const BlockContext& ctx) {
  ShapingParameters scalars;
  ShapingListParameters lists;
  std::vector<std::string> keys = ShapingFilterRequiredKeys(type);
  for (const std::string& key : keys)
    if (!r.Has(key) && r.QuantityKey(key, key == "q").empty())
      r.Fail(key, "missing (required for type " + type + ")");
  const std::vector<std::string> optional = ShapingFilterOptionalKeys(type);
  keys.insert(keys.end(), optional.begin(), optional.end());
  for (const std::string& key : keys) {
    if (key == "coefficients") {
      if (r.Has(key)) lists[key] = [&] {
          const Vector v = r.VectorValue(key);
          return std::vector<double>(v.data(), v.data() + v.size());
        }();
      continue;
    }
    std::optional<double> v;
    if (IsPositiveKey(key)) v = r.PositiveQuantity(key);
    else if (IsNonNegativeKey(key)) v = r.NonNegativeQuantity(key, key == "q");
    else v = r.Quantity(key, false);
    if (v) scalars[key] = *v;
  }
  ShapingFilter filter;
  try {
    filter = MakeShapingFilter(type, scalars, lists);
  } catch (const std::invalid_argument& e) {
    // Name the key the library complains about when the message mentions one we hold.
    const std::string what = e.what();
    std::string key = "type";
    for (const std::string& k : keys)
      if (what.find("'" + k + "'") != std::string::npos || what.find(k + " ") == 0 ||
          what.find(" " + k + " ") != std::string::npos) {
        const std::string spelled = r.QuantityKey(k, k == "q");
        key = spelled.empty() ? k : spelled;
        break;
      }
    r.Fail(key, what);
  }
  const std::string unit = r.String("units", "");
  BlockPart part;
  if (IsDiscreteTime(filter)) {
    if (!ctx.discrete)
      r.Fail("type", "'" + type + "' is a discrete-time process: use it in a model with "
                     "time: discrete");
    const DiscreteModel d = *ExactDiscretization(filter, 1.0);
    const Eigen::Index n = d.Phi.rows();
    part.model.F = d.Phi;
    part.model.G = Matrix::Zero(n, 1);
    part.model.G(0, 0) = 1.0;
    part.model.Qc = Matrix::Constant(1, 1, d.Qd(0, 0));
    part.model.noise_names = {"w"};
    part.model.H = Matrix::Zero(1, n);
    part.model.H(0, 0) = 1.0;
    part.model.R = Matrix::Zero(1, 1);
    part.model.output_names = {"y"};
    part.P0 = InitialCovariance(filter);
    for (Eigen::Index i = 0; i < n; ++i) part.local_names.push_back("y" + std::to_string(-i));
    part.local_names[0] = "y";
    part.units.assign(static_cast<size_t>(n), unit);
    part.output_units = {unit};
    return part;
  }
  if (ctx.discrete)
    r.Fail("type", "'" + type + "' is a continuous-time process: a discrete model takes "
                   "custom and ar blocks only");
  const LinearModel model = ToLinearModel(filter, ctx.name);
  part = PartFromModel(model, InitialCovariance(filter), ctx.name);
  for (size_t i = 0; i < part.local_names.size(); ++i) {
    const std::string& s = part.local_names[i];
    if (unit.empty()) break;
    if (s == "x" || s == "x1") part.units[i] = unit;
    else if (s == "rate") part.units[i] = unit + "/s";
    else if (s == "accel") part.units[i] = unit + "/s^2";
  }
  part.output_units.assign(part.model.output_names.size(), unit);
  return part;
}

}  // namespace covprop::model_file_internal
