/// \file
/// The `gnss_clock` block: clock bias and drift, from Allan coefficients or PSDs
/// (docs/model-files.md, "gnss_clock").

#include "covprop/models/augmentation.hpp"
#include "model_file_blocks.hpp"

namespace covprop::model_file_internal {

BlockPart BuildClock(MapReader& r, const BlockContext& ctx) {
  GnssClockConfig c;
  const std::string unit = r.String("units", "m");
  if (unit != "m" && unit != "s") r.Fail("units", "must be 'm' or 's', got '" + unit + "'");
  const bool allan = r.Has("h0") || r.Has("h_minus2");
  const double sb = r.NonNegativeQuantity("sigma0_bias").value_or(0.0);
  const double sd = r.NonNegativeQuantity("sigma0_drift").value_or(0.0);
  if (allan) {
    if (r.Has("q_bias") || r.Has("q_drift"))
      r.Fail("h0", "give either the Allan coefficients h0, h_minus2 or q_bias, q_drift");
    const double h0 = r.Number("h0");
    const double h2 = r.Number("h_minus2");
    if (h0 < 0.0) r.Fail("h0", "must be >= 0, got " + Num(h0));
    if (h2 < 0.0) r.Fail("h_minus2", "must be >= 0, got " + Num(h2));
    c = GnssClockConfig::FromAllan(h0, h2, sb, sd, unit == "m" ? 299792458.0 : 1.0);
  } else {
    c.q_bias = r.NonNegativeQuantity("q_bias").value_or(0.0);
    c.q_drift = r.NonNegativeQuantity("q_drift").value_or(0.0);
    c.sigma0_bias = sb;
    c.sigma0_drift = sd;
  }
  std::string why;
  if (!c.IsValid(&why)) r.Fail("type", why);
  const ErrorModel em = BuildGnssClockModel(c, ctx.name);
  BlockPart part = PartFromModel(em.model, em.P0, ctx.name);
  part.units = {unit, unit + "/s"};
  part.output_units.assign(part.model.output_names.size(), unit);
  return part;
}

}  // namespace covprop::model_file_internal
