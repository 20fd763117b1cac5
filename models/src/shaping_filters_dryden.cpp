/// \file
/// Dryden turbulence, first- and second-order forms (Problem 4.4, corrected:
/// docs/shaping-filters.md#dryden-turbulence-problem-44-corrected), built on the Gauss–Markov
/// filters.

#include <cmath>

#include "covprop/models/shaping_filters.hpp"
#include "covprop/models/units.hpp"
#include "shaping_filters_internal.hpp"

namespace covprop {

using namespace shaping_internal;

// --- Dryden ----------------------------------------------------------------------------------

bool DrydenFirstOrder::IsValid(std::string* error) const {
  return Positive(sigma, "dryden", "sigma", error) &&
         Positive(length_scale, "dryden", "length_scale", error) &&
         Positive(airspeed, "dryden", "airspeed", error);
}

FirstOrderGaussMarkov DrydenFirstOrder::AsGaussMarkov() const {
  Require(*this);
  return FirstOrderGaussMarkov{sigma, length_scale / airspeed};
}

LinearModel DrydenFirstOrder::Model(const std::string& block_name) const {
  return AsGaussMarkov().Model(block_name);
}
double DrydenFirstOrder::Autocorrelation(double lag) const {
  return AsGaussMarkov().Autocorrelation(lag);
}
double DrydenFirstOrder::Psd(double omega) const { return AsGaussMarkov().Psd(omega); }
double DrydenFirstOrder::OneSidedPsd(double omega) const {
  Require(*this);
  const double x = length_scale * omega / airspeed;
  return sigma * sigma * (2.0 * length_scale / (units::kPi * airspeed)) / (1.0 + x * x);
}
std::optional<double> DrydenFirstOrder::SteadyVariance() const {
  return AsGaussMarkov().SteadyVariance();
}
std::optional<Matrix> DrydenFirstOrder::StationaryCovariance() const {
  return AsGaussMarkov().StationaryCovariance();
}
Matrix DrydenFirstOrder::InitialCovariance() const { return AsGaussMarkov().InitialCovariance(); }
DiscreteModel DrydenFirstOrder::Discrete(double dt) const { return AsGaussMarkov().Discrete(dt); }

bool DrydenSecondOrder::IsValid(std::string* error) const {
  return Positive(sigma, "dryden", "sigma", error) &&
         Positive(length_scale, "dryden", "length_scale", error) &&
         Positive(airspeed, "dryden", "airspeed", error);
}

SecondOrderGaussMarkov DrydenSecondOrder::AsSecondOrder() const {
  Require(*this);
  const double tau = length_scale / airspeed;
  SecondOrderGaussMarkov f;
  f.omega_n = 1.0 / tau;
  f.zeta = 1.0;
  f.q = 1.0;
  // sigma sqrt(tau) (1 + sqrt(3) tau s) / (1 + tau s)^2, divided through by tau^2.
  f.a = sigma * std::sqrt(3.0 * tau) / tau;
  f.b = sigma * std::sqrt(tau) / (tau * tau);
  return f;
}

LinearModel DrydenSecondOrder::Model(const std::string& block_name) const {
  return AsSecondOrder().Model(block_name);
}
double DrydenSecondOrder::Autocorrelation(double lag) const {
  Require(*this);
  const double x = std::abs(lag) * airspeed / length_scale;
  return sigma * sigma * (1.0 - 0.5 * x) * std::exp(-x);
}
double DrydenSecondOrder::Psd(double omega) const {
  Require(*this);
  const double tau = length_scale / airspeed;
  const double x2 = (omega * tau) * (omega * tau);
  return sigma * sigma * tau * (1.0 + 3.0 * x2) / ((1.0 + x2) * (1.0 + x2));
}
double DrydenSecondOrder::OneSidedPsd(double omega) const { return Psd(omega) / units::kPi; }
std::optional<double> DrydenSecondOrder::SteadyVariance() const {
  Require(*this);
  return sigma * sigma;
}
std::optional<Matrix> DrydenSecondOrder::StationaryCovariance() const {
  return AsSecondOrder().StationaryCovariance();
}
Matrix DrydenSecondOrder::InitialCovariance() const { return AsSecondOrder().InitialCovariance(); }
DiscreteModel DrydenSecondOrder::Discrete(double dt) const { return AsSecondOrder().Discrete(dt); }

}  // namespace covprop
