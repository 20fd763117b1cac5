#include "covprop/models/units.hpp"
#include "covprop/core/error.hpp"
#include "covprop/models/internal/format.hpp"

#include <cmath>
#include <stdexcept>

namespace covprop::units {
namespace {

/// g(x) = 1 - (3 - 4 e^{-x} + e^{-2x}) / (2x), the bracket of the Gauss–Markov Allan
/// variance at x = T / tau. For small x the closed form cancels; its series
/// g(x) = sum_{k>=3} (-1)^{k+1} (2^k - 4) x^{k-1} / (2 k!) (x^2/3 - x^3/4 + ...) is used there.
double AllanBracket(double x) {
  if (x < 0.5) {
    double sum = 0.0;
    double xpow = x * x;  // x^{k-1} for k = 3
    double fact = 6.0;    // k!
    double two_k = 8.0;   // 2^k
    for (int k = 3; k < 40; ++k) {
      const double sign = (k % 2 == 1) ? 1.0 : -1.0;
      sum += sign * (two_k - 4.0) * xpow / (2.0 * fact);
      xpow *= x;
      fact *= (k + 1);
      two_k *= 2.0;
    }
    return sum;
  }
  return 1.0 - (3.0 - 4.0 * std::exp(-x) + std::exp(-2.0 * x)) / (2.0 * x);
}

/// sigma_A / sigma of a unit Gauss–Markov process (tau = 1) at x = T / tau.
double UnitAllan(double x) { return std::sqrt(2.0 / x * AllanBracket(x)); }

struct Peak {
  double x;
  double value;
};

/// Golden-section maximization of UnitAllan on [0.5, 5] (unimodal there).
Peak FindPeak() {
  const double r = 0.5 * (std::sqrt(5.0) - 1.0);
  double lo = 0.5, hi = 5.0;
  double x1 = hi - r * (hi - lo), x2 = lo + r * (hi - lo);
  double f1 = UnitAllan(x1), f2 = UnitAllan(x2);
  for (int i = 0; i < 200 && hi - lo > 1e-12; ++i) {
    if (f1 < f2) {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + r * (hi - lo);
      f2 = UnitAllan(x2);
    } else {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - r * (hi - lo);
      f1 = UnitAllan(x1);
    }
  }
  const double x = 0.5 * (lo + hi);
  return {x, UnitAllan(x)};
}

const Peak& ThePeak() {
  static const Peak peak = FindPeak();
  return peak;
}

}  // namespace

double FlickerAllanFactor() { return std::sqrt(2.0 * std::log(2.0) / kPi); }

double DegToRad(double deg) { return deg * kDegree; }
double DegPerSecondToRadPerSecond(double deg_per_s) { return deg_per_s * kDegree; }
double DegPerHourToRadPerSecond(double deg_per_h) { return deg_per_h * kDegree / kHour; }
double GToMetersPerSecondSquared(double g) { return g * kStandardGravity; }
double MilliGToMetersPerSecondSquared(double mg) { return mg * 1e-3 * kStandardGravity; }
double MicroGToMetersPerSecondSquared(double ug) { return ug * 1e-6 * kStandardGravity; }
double PpmToUnitless(double ppm) { return ppm * 1e-6; }
double ArcsecToRad(double arcsec) { return arcsec * kDegree / kHour; }

// N deg/sqrt(h): sigma after t hours is N sqrt(t) deg = N (pi/180) sqrt(t s / 3600) rad.
double AngleRandomWalkToSI(double deg_per_sqrt_h) { return deg_per_sqrt_h * kDegree / kSqrtHour; }
double RateNoiseDensityToSI(double deg_per_s_per_sqrt_hz) {
  return deg_per_s_per_sqrt_hz * kDegree;
}
double DegPerHourPerSqrtHzToSI(double deg_per_h_per_sqrt_hz) {
  return deg_per_h_per_sqrt_hz * kDegree / kHour;
}
double VelocityRandomWalkToSI(double m_per_s_per_sqrt_h) { return m_per_s_per_sqrt_h / kSqrtHour; }
double MicroGPerSqrtHzToSI(double ug_per_sqrt_hz) {
  return ug_per_sqrt_hz * 1e-6 * kStandardGravity;
}
// K (deg/h)/sqrt(h): rate sigma after t hours is K sqrt(t) deg/h.
double RateRandomWalkToSI(double deg_per_h_per_sqrt_h) {
  return deg_per_h_per_sqrt_h * kDegree / kHour / kSqrtHour;
}
double AccelerationRandomWalkToSI(double m_per_s_per_h_per_sqrt_h) {
  return m_per_s_per_h_per_sqrt_h / kHour / kSqrtHour;
}

double RandomWalkQc(double coefficient) {
  if (!std::isfinite(coefficient))
    throw InputError("random-walk coefficient must be finite, got " + FormatNumber(coefficient));
  return coefficient * coefficient;
}

double AngleRandomWalkQc(double deg_per_sqrt_h) {
  return RandomWalkQc(AngleRandomWalkToSI(deg_per_sqrt_h));
}

double GaussMarkovQc(double sigma, double tau) {
  if (!(std::isfinite(sigma) && sigma >= 0))
    throw InputError("Gauss-Markov sigma must be finite and >= 0, got " + FormatNumber(sigma));
  if (!(std::isfinite(tau) && tau > 0))
    throw InputError("Gauss-Markov tau must be finite and > 0, got " + FormatNumber(tau));
  return 2.0 * sigma * sigma / tau;
}

const char* ToString(BiasInstabilityConvention convention) {
  switch (convention) {
    case BiasInstabilityConvention::kFlickerCoefficient:
      return "flicker-coefficient";
    case BiasInstabilityConvention::kDirect:
      return "direct";
    case BiasInstabilityConvention::kAllanPeak:
      return "allan-peak";
  }
  return "unknown";
}

bool FromString(const std::string& text, BiasInstabilityConvention* convention) {
  for (auto c : {BiasInstabilityConvention::kFlickerCoefficient, BiasInstabilityConvention::kDirect,
                 BiasInstabilityConvention::kAllanPeak}) {
    if (text == ToString(c)) {
      if (convention) *convention = c;
      return true;
    }
  }
  return false;
}

double BiasInstabilityToGaussMarkovSigma(double bias_instability,
                                         BiasInstabilityConvention convention) {
  if (!(std::isfinite(bias_instability) && bias_instability >= 0))
    throw InputError("bias instability must be finite and >= 0, got " +
                                FormatNumber(bias_instability));
  switch (convention) {
    case BiasInstabilityConvention::kFlickerCoefficient:
      return bias_instability / FlickerAllanFactor();
    case BiasInstabilityConvention::kDirect:
      return bias_instability;
    case BiasInstabilityConvention::kAllanPeak:
      return bias_instability / GaussMarkovAllanPeakRatio();
  }
  throw InputError("unknown bias-instability convention");
}

double GaussMarkovAllanDeviation(double sigma, double tau, double averaging_time) {
  if (!(std::isfinite(sigma) && sigma >= 0))
    throw InputError("Gauss-Markov sigma must be finite and >= 0, got " + FormatNumber(sigma));
  if (!(std::isfinite(tau) && tau > 0))
    throw InputError("Gauss-Markov tau must be finite and > 0, got " + FormatNumber(tau));
  if (!(std::isfinite(averaging_time) && averaging_time > 0))
    throw InputError("averaging time must be finite and > 0, got " +
                                FormatNumber(averaging_time));
  return sigma * UnitAllan(averaging_time / tau);
}

double GaussMarkovAllanPeakRatio() { return ThePeak().value; }
double GaussMarkovAllanPeakTime() { return ThePeak().x; }

}  // namespace covprop::units
