/// \file
/// Random constants, walks, ramps, the triple integrator, white noise and the first-order
/// Gauss–Markov process (docs/shaping-filters.md).

#include <cmath>

#include "covprop/models/shaping_filters.hpp"
#include "shaping_filters_internal.hpp"

namespace covprop {

using namespace shaping_internal;

// --- WhiteNoise ------------------------------------------------------------------------------

bool WhiteNoise::IsValid(std::string* error) const {
  return NonNegative(q, "white_noise", "q", error);
}

LinearModel WhiteNoise::Model(const std::string& block_name) const {
  Require(*this);
  LinearModel m = MakeModel(block_name, {}, Matrix::Zero(0, 0), Vector(), 0.0);
  m.R(0, 0) = q;
  m.Validate();
  return m;
}

double WhiteNoise::Autocorrelation(double tau) const {
  Require(*this);
  return tau == 0.0 ? (q > 0 ? kInf : 0.0) : 0.0;
}

double WhiteNoise::Psd(double) const {
  Require(*this);
  return q;
}

// --- RandomConstant --------------------------------------------------------------------------

bool RandomConstant::IsValid(std::string* error) const {
  return Positive(sigma, "random_constant", "sigma", error);
}

LinearModel RandomConstant::Model(const std::string& block_name) const {
  Require(*this);
  return MakeModel(block_name, {"x"}, Matrix::Zero(1, 1), Vector(), 0.0);
}

double RandomConstant::Autocorrelation(double) const {
  Require(*this);
  return sigma * sigma;
}

double RandomConstant::Psd(double omega) const {
  Require(*this);
  return omega == 0.0 ? kInf : 0.0;
}

std::optional<double> RandomConstant::SteadyVariance() const {
  Require(*this);
  return sigma * sigma;
}

std::optional<Matrix> RandomConstant::StationaryCovariance() const {
  Require(*this);
  return Scalar(sigma * sigma);
}

Matrix RandomConstant::InitialCovariance() const { return *StationaryCovariance(); }

DiscreteModel RandomConstant::Discrete(double dt) const {
  Require(*this);
  RequireStep(dt);
  return {Scalar(1.0), Scalar(0.0)};
}

// --- RandomWalk ------------------------------------------------------------------------------

bool RandomWalk::IsValid(std::string* error) const {
  return Positive(q, "random_walk", "q", error) &&
         NonNegative(sigma0, "random_walk", "sigma0", error);
}

LinearModel RandomWalk::Model(const std::string& block_name) const {
  Require(*this);
  return MakeModel(block_name, {"x"}, Matrix::Zero(1, 1), Vector::Ones(1), q);
}

Matrix RandomWalk::InitialCovariance() const {
  Require(*this);
  return Scalar(sigma0 * sigma0);
}

DiscreteModel RandomWalk::Discrete(double dt) const {
  Require(*this);
  RequireStep(dt);
  return {Scalar(1.0), Scalar(q * dt)};
}

// --- RandomRamp ------------------------------------------------------------------------------

bool RandomRamp::IsValid(std::string* error) const {
  if (!NonNegative(q, "random_ramp", "q", error) ||
      !NonNegative(sigma0, "random_ramp", "sigma0", error) ||
      !NonNegative(sigma_rate0, "random_ramp", "sigma_rate0", error))
    return false;
  if (q == 0 && sigma0 == 0 && sigma_rate0 == 0)
    return Invalid(error, "random_ramp: q, sigma0 and sigma_rate0 are all 0 (a zero process)");
  return true;
}

LinearModel RandomRamp::Model(const std::string& block_name) const {
  Require(*this);
  Matrix F(2, 2);
  F << 0, 1, 0, 0;
  return MakeModel(block_name, {"x", "rate"}, F, Eigen::Vector2d(0, 1), q);
}

Matrix RandomRamp::InitialCovariance() const {
  Require(*this);
  return Eigen::Vector2d(sigma0 * sigma0, sigma_rate0 * sigma_rate0).asDiagonal();
}

DiscreteModel RandomRamp::Discrete(double dt) const {
  Require(*this);
  RequireStep(dt);
  DiscreteModel d;
  d.Phi.resize(2, 2);
  d.Phi << 1, dt, 0, 1;
  const double dt2 = dt * dt;
  d.Qd.resize(2, 2);
  // Table 4.5 row 3 with the correction of docs/references.md#corrections (the print has
  // dt^3/2 and dt^2/dt).
  d.Qd << q * dt2 * dt / 3.0, q * dt2 / 2.0, q * dt2 / 2.0, q * dt;
  return d;
}

// --- TripleIntegrator ------------------------------------------------------------------------

bool TripleIntegrator::IsValid(std::string* error) const {
  return Positive(q, "triple_integrator", "q", error) &&
         NonNegative(sigma0, "triple_integrator", "sigma0", error) &&
         NonNegative(sigma_rate0, "triple_integrator", "sigma_rate0", error) &&
         NonNegative(sigma_accel0, "triple_integrator", "sigma_accel0", error);
}

LinearModel TripleIntegrator::Model(const std::string& block_name) const {
  Require(*this);
  Matrix F = Matrix::Zero(3, 3);
  F(0, 1) = 1;
  F(1, 2) = 1;
  return MakeModel(block_name, {"x", "rate", "accel"}, F, Eigen::Vector3d(0, 0, 1), q);
}

Matrix TripleIntegrator::InitialCovariance() const {
  Require(*this);
  return Eigen::Vector3d(sigma0 * sigma0, sigma_rate0 * sigma_rate0, sigma_accel0 * sigma_accel0)
      .asDiagonal();
}

DiscreteModel TripleIntegrator::Discrete(double dt) const {
  Require(*this);
  RequireStep(dt);
  DiscreteModel d;
  const double t2 = dt * dt, t3 = t2 * dt, t4 = t3 * dt, t5 = t4 * dt;
  d.Phi.resize(3, 3);
  d.Phi << 1, dt, t2 / 2, 0, 1, dt, 0, 0, 1;
  d.Qd.resize(3, 3);
  d.Qd << t5 / 20, t4 / 8, t3 / 6, t4 / 8, t3 / 3, t2 / 2, t3 / 6, t2 / 2, dt;
  d.Qd *= q;
  return d;
}

// --- FirstOrderGaussMarkov -------------------------------------------------------------------

bool FirstOrderGaussMarkov::IsValid(std::string* error) const {
  return Positive(sigma, "gauss_markov", "sigma", error) &&
         Positive(tau, "gauss_markov", "tau", error);
}

double FirstOrderGaussMarkov::Qc() const {
  Require(*this);
  return 2.0 * sigma * sigma / tau;
}

LinearModel FirstOrderGaussMarkov::Model(const std::string& block_name) const {
  Require(*this);
  return MakeModel(block_name, {"x"}, Scalar(-1.0 / tau), Vector::Ones(1), Qc());
}

double FirstOrderGaussMarkov::Autocorrelation(double lag) const {
  Require(*this);
  return sigma * sigma * std::exp(-std::abs(lag) / tau);
}

double FirstOrderGaussMarkov::Psd(double omega) const {
  Require(*this);
  // 2 sigma^2 beta / (w^2 + beta^2) = 2 sigma^2 tau / (1 + (w tau)^2) (Example 4.1, corrected).
  const double wt = omega * tau;
  return 2.0 * sigma * sigma * tau / (1.0 + wt * wt);
}

std::optional<double> FirstOrderGaussMarkov::SteadyVariance() const {
  Require(*this);
  return sigma * sigma;
}

std::optional<Matrix> FirstOrderGaussMarkov::StationaryCovariance() const {
  Require(*this);
  return Scalar(sigma * sigma);
}

Matrix FirstOrderGaussMarkov::InitialCovariance() const { return *StationaryCovariance(); }

DiscreteModel FirstOrderGaussMarkov::Discrete(double dt) const {
  Require(*this);
  RequireStep(dt);
  // Qd = sigma^2 (1 - e^{-2 dt/tau}) with expm1 so a small step keeps full relative accuracy.
  return {Scalar(std::exp(-dt / tau)), Scalar(-sigma * sigma * std::expm1(-2.0 * dt / tau))};
}

}  // namespace covprop
