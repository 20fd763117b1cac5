/// \file
/// The second-order Gauss–Markov process / damped oscillator and the sinusoid: the closed forms
/// of e^{F t} and of the noise integral (docs/shaping-filters.md#second-order-closed-form).

#include <algorithm>
#include <cmath>
#include <vector>

#include "covprop/models/shaping_filters.hpp"
#include "covprop/core/internal/symmetric.hpp"
#include "shaping_filters_internal.hpp"

namespace covprop {

using namespace shaping_internal;

namespace {

/// e^{-sigma t} c(t) and e^{-sigma t} s(t) for the companion matrix
/// F = [[0, 1], [-w_n^2, -2 sigma]] (sigma = zeta w_n), where e^{F t} = e^{-sigma t}
/// (c I + s (F + sigma I)), c = cos(w_d t), s = sin(w_d t)/w_d (under-damped),
/// c = 1, s = t (critical), c = cosh(mu t), s = sinh(mu t)/mu (over-damped).
void DampedCosSin(double omega_n, double zeta, double t, double* ec, double* es) {
  const double sigma = zeta * omega_n;
  if (zeta < 1.0) {
    const double wd = omega_n * std::sqrt((1.0 - zeta) * (1.0 + zeta));
    const double e = std::exp(-sigma * t);
    *ec = e * std::cos(wd * t);
    *es = e * std::sin(wd * t) / wd;
  } else if (zeta == 1.0) {
    const double e = std::exp(-sigma * t);
    *ec = e;
    *es = e * t;
  } else {
    const double mu = omega_n * std::sqrt((zeta - 1.0) * (zeta + 1.0));
    const double mt = mu * t;
    if (mt < 0.5) {
      const double e = std::exp(-sigma * t);
      *ec = e * std::cosh(mt);
      *es = e * std::sinh(mt) / mu;
    } else {
      // Exponentials of the two real eigenvalues directly: cosh(mu t) alone may overflow.
      // mu < sigma here, so both exponents are <= 0.
      const double slow = std::exp((mu - sigma) * t);
      const double fast = std::exp(-(mu + sigma) * t);
      *ec = 0.5 * (slow + fast);
      *es = 0.5 * (slow - fast) / mu;
    }
  }
}

Matrix CompanionF(double omega_n, double zeta) {
  Matrix F(2, 2);
  F << 0.0, 1.0, -omega_n * omega_n, -2.0 * zeta * omega_n;
  return F;
}

Matrix CompanionPhi(double omega_n, double zeta, double t) {
  double ec = 0, es = 0;
  DampedCosSin(omega_n, zeta, t, &ec, &es);
  const double sigma = zeta * omega_n;
  Matrix Phi(2, 2);
  Phi << ec + sigma * es, es, -omega_n * omega_n * es, ec - sigma * es;
  return Phi;
}

/// Z(T) = int_0^T e^{F s} e_2 e_2' e^{F' s} ds for the companion F (unit intensity on the
/// second state). Power series of the integrand on a step h = T / 2^k with ||F||_1 h <= 1/2
/// (every term positive-leading, so no cancellation), then exact doubling
/// Z(2h) = Z(h) + Phi(h) Z(h) Phi(h)'.
Matrix CompanionNoiseIntegral(double omega_n, double zeta, double T) {
  const Matrix F = CompanionF(omega_n, zeta);
  const double norm = std::max(omega_n * omega_n, 1.0 + 2.0 * zeta * omega_n);
  int doublings = 0;
  double h = T;
  while (norm * h > 0.5 && doublings < 2000) {
    h *= 0.5;
    ++doublings;
  }
  // v_k = (F h)^k e_2 / k!; Z(h) = h sum_{j,k} v_j v_k' / (j + k + 1).
  constexpr int kTerms = 30;
  std::vector<Eigen::Vector2d> v(kTerms);
  v[0] = Eigen::Vector2d(0.0, 1.0);
  const Eigen::Matrix2d Fh = F * h;
  for (int k = 1; k < kTerms; ++k) v[k] = Fh * v[k - 1] / static_cast<double>(k);
  Eigen::Matrix2d Z = Eigen::Matrix2d::Zero();
  // Sum from the smallest terms up.
  for (int j = kTerms - 1; j >= 0; --j)
    for (int k = kTerms - 1; k >= 0; --k) Z += v[j] * v[k].transpose() / double(j + k + 1);
  Z *= h;
  Symmetrize(&Z);
  for (int i = 0; i < doublings; ++i) {
    const Eigen::Matrix2d Phi = CompanionPhi(omega_n, zeta, h);
    Z = (Z + Phi * Z * Phi.transpose()).eval();
    Symmetrize(&Z);
    h *= 2.0;
  }
  return Z;
}

}  // namespace

// --- SecondOrderGaussMarkov ------------------------------------------------------------------

SecondOrderGaussMarkov SecondOrderGaussMarkov::FromSigma(double sigma, double omega_n,
                                                         double zeta) {
  std::string error;
  if (!Positive(sigma, "second_order_gauss_markov", "sigma", &error) ||
      !Positive(omega_n, "second_order_gauss_markov", "omega_n", &error) ||
      !Positive(zeta, "second_order_gauss_markov", "zeta (with sigma)", &error))
    throw InputError(error);
  SecondOrderGaussMarkov f;
  f.omega_n = omega_n;
  f.zeta = zeta;
  f.a = 0.0;
  f.b = 1.0;
  f.q = 4.0 * zeta * omega_n * omega_n * omega_n * sigma * sigma;
  return f;
}

SecondOrderGaussMarkov SecondOrderGaussMarkov::FromResonator(double omega_r, double tau_d,
                                                             double q) {
  std::string error;
  if (!NonNegative(omega_r, "damped_oscillator", "omega_r", &error) ||
      !Positive(tau_d, "damped_oscillator", "tau_d", &error) ||
      !Positive(q, "damped_oscillator", "q", &error))
    throw InputError(error);
  SecondOrderGaussMarkov f;
  f.omega_n = std::sqrt(omega_r * omega_r + 1.0 / (tau_d * tau_d));
  f.zeta = 1.0 / (tau_d * f.omega_n);
  f.q = q;
  f.a = 0.0;
  f.b = 1.0;
  return f;
}

bool SecondOrderGaussMarkov::IsValid(std::string* error) const {
  const char* name = "second_order_gauss_markov";
  if (!Positive(omega_n, name, "omega_n", error) || !NonNegative(zeta, name, "zeta", error) ||
      !Positive(q, name, "q", error))
    return false;
  if (!std::isfinite(a) || !std::isfinite(b))
    return Invalid(error, std::string(name) + ": a and b must be finite, got a = " +
                              FormatNumber(a) + ", b = " + FormatNumber(b));
  if (a == 0 && b == 0) return Invalid(error, std::string(name) + ": a and b are both 0");
  return true;
}

LinearModel SecondOrderGaussMarkov::Model(const std::string& block_name) const {
  Require(*this);
  // Example 4.2: G = [a, b - 2 a zeta w_n]'.
  return MakeModel(block_name, {"x1", "x2"}, CompanionF(omega_n, zeta),
                   Eigen::Vector2d(a, b - 2.0 * a * zeta * omega_n), q);
}

double SecondOrderGaussMarkov::Psd(double omega) const {
  Require(*this);
  // |den(jw)|^2 = (w_n^2 - w^2)^2 + (2 zeta w_n w)^2 = w^4 + 2 w_n^2 (2 zeta^2 - 1) w^2 + w_n^4,
  // written as a sum of squares so it never goes negative by rounding.
  const double re = omega_n * omega_n - omega * omega;
  const double im = 2.0 * zeta * omega_n * omega;
  return q * (a * a * omega * omega + b * b) / (re * re + im * im);
}

std::optional<Matrix> SecondOrderGaussMarkov::StationaryCovariance() const {
  Require(*this);
  if (zeta == 0.0) return std::nullopt;
  // With T = b I + a F (commutes with F, T e_2 = G): P = q T diag(1/(4 zeta w_n^3),
  // 1/(4 zeta w_n)) T' (Example 4.9 for a = 0, b = 1).
  const Matrix F = CompanionF(omega_n, zeta);
  const Matrix T = b * Matrix::Identity(2, 2) + a * F;
  const double s = zeta * omega_n;
  const Eigen::Vector2d d(1.0 / (4.0 * s * omega_n * omega_n), 1.0 / (4.0 * s));
  Matrix P = q * T * d.asDiagonal() * T.transpose();
  Symmetrize(&P);
  return P;
}

std::optional<double> SecondOrderGaussMarkov::SteadyVariance() const {
  const auto P = StationaryCovariance();
  if (!P) return std::nullopt;
  return (*P)(0, 0);
}

double SecondOrderGaussMarkov::Autocorrelation(double lag) const {
  const auto P = StationaryCovariance();
  if (!P) throw InputError("second_order_gauss_markov: zeta = 0 is not stationary");
  const Matrix Phi = CompanionPhi(omega_n, zeta, std::abs(lag));
  return Phi.row(0).dot(P->col(0));
}

Matrix SecondOrderGaussMarkov::InitialCovariance() const {
  const auto P = StationaryCovariance();
  return P ? *P : Matrix::Zero(2, 2);
}

DiscreteModel SecondOrderGaussMarkov::Discrete(double dt) const {
  Require(*this);
  RequireStep(dt);
  DiscreteModel d;
  d.Phi = CompanionPhi(omega_n, zeta, dt);
  const Matrix T = b * Matrix::Identity(2, 2) + a * CompanionF(omega_n, zeta);
  d.Qd = q * T * CompanionNoiseIntegral(omega_n, zeta, dt) * T.transpose();
  Symmetrize(&d.Qd);
  return d;
}

// --- Sinusoid --------------------------------------------------------------------------------

bool Sinusoid::IsValid(std::string* error) const {
  return Positive(sigma, "sinusoid", "sigma", error) &&
         Positive(omega0, "sinusoid", "omega0", error);
}

LinearModel Sinusoid::Model(const std::string& block_name) const {
  Require(*this);
  Matrix F(2, 2);
  F << 0, 1, -omega0 * omega0, 0;
  return MakeModel(block_name, {"x", "rate"}, F, Vector(), 0.0);
}

double Sinusoid::Autocorrelation(double lag) const {
  Require(*this);
  return sigma * sigma * std::cos(omega0 * lag);
}

double Sinusoid::Psd(double omega) const {
  Require(*this);
  return std::abs(omega) == omega0 ? kInf : 0.0;
}

std::optional<double> Sinusoid::SteadyVariance() const {
  Require(*this);
  return sigma * sigma;
}

std::optional<Matrix> Sinusoid::StationaryCovariance() const {
  Require(*this);
  // Random phase: x = A sin(w0 t + theta), rate = A w0 cos(...): uncorrelated, variances
  // sigma^2 and w0^2 sigma^2 (Table 4.1 prints diag(sigma^2, 0), which is not stationary).
  return Matrix(Eigen::Vector2d(sigma * sigma, omega0 * omega0 * sigma * sigma).asDiagonal());
}

Matrix Sinusoid::InitialCovariance() const { return *StationaryCovariance(); }

DiscreteModel Sinusoid::Discrete(double dt) const {
  Require(*this);
  RequireStep(dt);
  const double c = std::cos(omega0 * dt), s = std::sin(omega0 * dt);
  DiscreteModel d;
  d.Phi.resize(2, 2);
  d.Phi << c, s / omega0, -omega0 * s, c;
  d.Qd = Matrix::Zero(2, 2);
  return d;
}

}  // namespace covprop
