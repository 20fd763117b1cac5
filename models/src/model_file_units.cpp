/// \file
/// The unit suffixes of model-file keys (docs/model-files.md#units): a key `<base>_<suffix>`
/// holds the value of `<base>` in the unit named by the suffix.

#include "covprop/models/units.hpp"
#include "model_file_reader.hpp"

namespace covprop::model_file_internal {

/// Linear units: SI value = number * factor.
const std::map<std::string, double>& LinearUnits() {
  static const std::map<std::string, double> table = [] {
    using namespace units;
    const double g = kStandardGravity;
    std::map<std::string, double> t;
    t["s"] = 1.0;
    t["ms"] = 1e-3;
    t["min"] = 60.0;
    t["h"] = kHour;
    t["m"] = 1.0;
    t["km"] = 1e3;
    t["m_per_s"] = 1.0;
    t["km_per_h"] = 1.0 / 3.6;
    t["rad"] = 1.0;
    t["mrad"] = 1e-3;
    t["urad"] = 1e-6;
    t["deg"] = DegToRad(1.0);
    t["arcsec"] = ArcsecToRad(1.0);
    t["rad_per_s"] = 1.0;
    t["deg_per_s"] = DegPerSecondToRadPerSecond(1.0);
    t["deg_per_h"] = DegPerHourToRadPerSecond(1.0);
    t["hz"] = 2.0 * kPi;  // a frequency in Hz for an angular-frequency key (rad/s)
    t["rad_per_s2"] = 1.0;
    t["deg_per_h_per_h"] = DegPerHourToRadPerSecond(1.0) / kHour;
    t["m_per_s2"] = 1.0;
    t["g"] = GToMetersPerSecondSquared(1.0);
    t["mg"] = MilliGToMetersPerSecondSquared(1.0);
    t["ug"] = MicroGToMetersPerSecondSquared(1.0);
    t["ppm"] = PpmToUnitless(1.0);
    t["percent"] = 1e-2;
    // Accelerometer g-squared nonlinearity k_A (s^2/m): ug/g^2 = 1e-6 g / g^2.
    t["ug_per_g2"] = 1e-6 / g;
    // Gyro mass unbalance U_g and compliance K_g multiply direction cosines (1 g = cosine 1).
    t["deg_per_h_per_g"] = DegPerHourToRadPerSecond(1.0);
    t["deg_per_h_per_g2"] = DegPerHourToRadPerSecond(1.0);
    t["deg_per_h_per_g_per_h"] = DegPerHourToRadPerSecond(1.0) / kHour;
    return t;
  }();
  return table;
}

/// Noise-density units of a random-walk coefficient N; the PSD is (N * factor)^2.
const std::map<std::string, double>& DensityUnits() {
  static const std::map<std::string, double> table = [] {
    using namespace units;
    std::map<std::string, double> t;
    t["per_sqrt_hz"] = 1.0;  // the coefficient already in SI units per sqrt(Hz) = sqrt(s)
    t["deg_per_sqrt_h"] = AngleRandomWalkToSI(1.0);
    t["deg_per_s_per_sqrt_hz"] = RateNoiseDensityToSI(1.0);
    t["deg_per_h_per_sqrt_hz"] = DegPerHourPerSqrtHzToSI(1.0);
    t["m_per_s_per_sqrt_h"] = VelocityRandomWalkToSI(1.0);
    t["ug_per_sqrt_hz"] = MicroGPerSqrtHzToSI(1.0);
    t["deg_per_h_per_sqrt_h"] = RateRandomWalkToSI(1.0);
    t["m_per_s_per_h_per_sqrt_h"] = AccelerationRandomWalkToSI(1.0);
    return t;
  }();
  return table;
}

}  // namespace covprop::model_file_internal
