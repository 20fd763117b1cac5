/// \file
/// The `accelerometer` and `gyroscope` blocks: the IMU error models of Examples 4.5 and 4.6 with
/// one random process per parameter group (docs/model-files.md).

#include "covprop/models/imu_error_models.hpp"
#include "covprop/models/units.hpp"
#include "model_file_blocks.hpp"

namespace covprop::model_file_internal {
namespace {

/// One parameter group: `{process: random_walk, sigma0_mg: 1, q: ...}`.
ParameterProcess ReadGroup(MapReader& parent, const std::string& key) {
  const YAML::Node node = parent.Get(key);
  MapReader r(parent.file(), node, parent.Key(key));
  ParameterProcess p;
  const std::string kind = r.String("process", "random_constant");
  if (!FromString(kind, &p.kind))
    r.Fail("process", "unknown process '" + kind +
                          "' (known: random_constant, random_walk, gauss_markov, random_ramp)");
  p.sigma0 = r.NonNegativeQuantity("sigma0").value_or(0.0);
  const bool walk = p.kind == ParameterProcessKind::kRandomWalk;
  const bool ramp = p.kind == ParameterProcessKind::kRandomRamp;
  const bool gm = p.kind == ParameterProcessKind::kGaussMarkov;
  if (walk || ramp) {
    const auto q = r.NonNegativeQuantity("q", true);
    if (!q) r.Fail("q", "missing (required for " + kind + ")");
    p.q = *q;
  }
  if (ramp) p.sigma0_rate = r.NonNegativeQuantity("sigma0_rate").value_or(0.0);
  if (gm) {
    const auto tau = r.PositiveQuantity("tau");
    if (!tau) r.Fail("tau", "missing (required for gauss_markov)");
    p.tau = *tau;
    const auto sigma = r.NonNegativeQuantity("sigma");
    const auto bi = r.NonNegativeQuantity("bias_instability");
    if (sigma && bi) r.Fail("bias_instability", "give either sigma or bias_instability");
    if (bi) {
      units::BiasInstabilityConvention conv = units::BiasInstabilityConvention::kFlickerCoefficient;
      const std::string c = r.String("convention", "flicker-coefficient");
      if (!units::FromString(c, &conv))
        r.Fail("convention", "unknown convention '" + c +
                                 "' (known: flicker-coefficient, direct, allan-peak)");
      p.sigma = units::BiasInstabilityToGaussMarkovSigma(*bi, conv);
    } else if (sigma) {
      p.sigma = *sigma;
    } else {
      r.Fail("sigma", "missing (required for gauss_markov, or give bias_instability)");
    }
    if (!(p.sigma > 0.0)) r.Fail(sigma ? "sigma" : "bias_instability", "must be > 0");
    // Starts stationary unless an initial sigma is given.
    if (r.QuantityKey("sigma0", false).empty()) p.sigma0 = p.sigma;
  }
  std::string why;
  if (!p.IsValid(&why)) r.Fail("process", why);
  r.Finish("a parameter group takes process, sigma0, q, sigma0_rate, sigma, "
           "bias_instability, convention, tau, each SI or with a unit suffix");
  return p;
}

/// `grade: tactical` (start from the library's tactical-grade figures) or `none` (the default).
bool TacticalGrade(MapReader& r) {
  const std::string grade = r.String("grade", "none");
  if (grade != "tactical" && grade != "none")
    r.Fail("grade", "unknown grade '" + grade + "' (known: tactical, none)");
  return grade == "tactical";
}

double ReadWhiteNoise(MapReader& r) {
  return r.NonNegativeQuantity("white_noise", true).value_or(0.0);
}

/// The unit of a parameter state, `unit`, or of a ramp's rate state `<parameter>.rate`, unit/s.
std::string UnitOf(const std::string& state, const char* unit) {
  const bool rate = state.size() > 5 && state.compare(state.size() - 5, 5, ".rate") == 0;
  return rate ? std::string(unit) + "/s" : std::string(unit);
}

Vector Vector3(double a, double b, double c) {
  Vector v(3);
  v << a, b, c;
  return v;
}

}  // namespace

BlockPart BuildAccelerometer(MapReader& r, const BlockContext& ctx) {
  AccelErrorConfig c;
  if (TacticalGrade(r)) c = TacticalGradeAccelConfig();
  for (auto [key, group] : {std::pair{"bias", &c.bias}, {"scale_factor", &c.scale_factor},
                            {"misalignment", &c.misalignment}, {"nonlinearity", &c.nonlinearity}})
    if (r.Has(key)) *group = ReadGroup(r, key);
  if (!r.QuantityKey("white_noise", true).empty()) c.white_noise_psd = ReadWhiteNoise(r);
  const Vector f = r.VectorQuantity("specific_force", 3)
                       .value_or(Vector3(0.0, 0.0, -units::kStandardGravity));
  std::string why;
  if (!c.IsValid(&why)) r.Fail("type", why);
  const ErrorModel em = BuildAccelErrorModel(c, Vec3(f), ctx.name);
  BlockPart part = PartFromModel(em.model, em.P0, ctx.name);
  part.white_noise_psd = c.white_noise_psd;
  for (size_t i = 0; i < part.local_names.size(); ++i) {
    const std::string& s = part.local_names[i];
    part.units[i] =
        UnitOf(s, s.rfind("b_A", 0) == 0 ? "m/s^2" : s.rfind("k_A", 0) == 0 ? "s^2/m" : "1");
  }
  part.output_units.assign(part.model.output_names.size(), "m/s^2");
  return part;
}

BlockPart BuildGyroscope(MapReader& r, const BlockContext& ctx) {
  GyroErrorConfig c;
  if (TacticalGrade(r)) c = TacticalGradeGyroConfig();
  for (auto [key, group] :
       {std::pair{"drift", &c.drift}, {"scale_factor", &c.scale_factor},
        {"misalignment", &c.misalignment}, {"mass_unbalance", &c.mass_unbalance},
        {"compliance", &c.compliance}, {"torquer_nonlinearity", &c.torquer_nonlinearity},
        {"drift_trend", &c.drift_trend}, {"unbalance_trend", &c.unbalance_trend}})
    if (r.Has(key)) *group = ReadGroup(r, key);
  if (!r.QuantityKey("white_noise", true).empty()) c.white_noise_psd = ReadWhiteNoise(r);
  const Vector w = r.VectorQuantity("angular_rate", 3).value_or(Vector3(0.0, 0.0, 0.0));
  const Vector g = r.VectorQuantity("gravity", 3)
                       .value_or(Vector3(0.0, 0.0, units::kStandardGravity));
  if (g.norm() == 0.0) r.Fail("gravity", "must not be the zero vector");
  std::string why;
  if (!c.IsValid(&why)) r.Fail("type", why);
  const ErrorModel em = BuildGyroErrorModel(c, Vec3(w), Vec3(g), ctx.name);
  BlockPart part = PartFromModel(em.model, em.P0, ctx.name);
  part.white_noise_psd = c.white_noise_psd;
  for (size_t i = 0; i < part.local_names.size(); ++i) {
    const std::string& s = part.local_names[i];
    const char* unit = "rad/s";
    if (s.rfind("h_g", 0) == 0 || s.rfind("T_g", 0) == 0) unit = "1";
    else if (s.rfind("b_gt", 0) == 0 || s.rfind("U_gt", 0) == 0) unit = "rad/s^2";
    part.units[i] = UnitOf(s, unit);
  }
  part.output_units.assign(part.model.output_names.size(), "rad/s");
  return part;
}

}  // namespace covprop::model_file_internal
