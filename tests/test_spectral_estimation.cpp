// Spectral estimates (solvers/spectral_estimation.hpp) of simulated signals against analytical
// spectra and autocorrelations, inside the estimators' confidence bands. Fixed seeds, so every
// statistical assertion is deterministic; a wrong normalization (a factor 2, dt or 2 pi) or a
// wrong sample path moves most bins far outside the bands.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/analysis/monte_carlo.hpp"
#include "covprop/analysis/spectral_estimation.hpp"

namespace covprop {
namespace {

constexpr double kPi = 3.14159265358979323846;

// First-order Gauss–Markov process: psi(tau) = sigma^2 e^{-beta |tau|},
// Psi(omega) = 2 sigma^2 beta / (omega^2 + beta^2); sampled every dt it is AR(1) with
// a = e^{-beta dt}, whose spectrum is dt sigma^2 (1 - a^2) / (1 - 2 a cos(omega dt) + a^2).
double GmPsi(double sigma, double beta, double tau) {
  return sigma * sigma * std::exp(-beta * std::fabs(tau));
}
double GmPsd(double sigma, double beta, double omega) {
  return 2 * sigma * sigma * beta / (omega * omega + beta * beta);
}
double GmSampledPsd(double sigma, double beta, double dt, double omega) {
  const double a = std::exp(-beta * dt);
  return dt * sigma * sigma * (1 - a * a) / (1 - 2 * a * std::cos(omega * dt) + a * a);
}

LinearModel GaussMarkov(double sigma, double beta) {
  LinearModel m;
  m.states.AddBlock("gm", {"x"});
  m.F = Matrix::Constant(1, 1, -beta);
  m.G = Matrix::Ones(1, 1);
  m.Qc = Matrix::Constant(1, 1, 2 * sigma * sigma * beta);
  m.noise_names = {"w"};
  m.H = Matrix::Zero(0, 1);
  m.R = Matrix::Zero(0, 0);
  return m;
}

// Bins (excluding omega = 0 and Nyquist) whose estimate lies outside the chi-square(dof) band
// at level `confidence` around `truth`.
int OutsideBand(const WelchEstimate& w, const std::function<double(double)>& truth,
                double confidence, int* checked) {
  const double lo = ChiSquareQuantile(0.5 * (1 - confidence), w.dof) / w.dof;
  const double hi = ChiSquareQuantile(0.5 * (1 + confidence), w.dof) / w.dof;
  int outside = 0;
  *checked = 0;
  for (Eigen::Index k = 1; k + 1 < w.psd.size(); ++k) {
    const double ratio = w.psd(k) / truth(w.omega(k));
    ++*checked;
    if (ratio < lo || ratio > hi) ++outside;
  }
  return outside;
}

TEST(SpectralEstimation, WhiteNoiseIsFlatAtDtTimesVariance) {
  const double dt = 0.02, s = 1.5;
  std::mt19937_64 engine(31);
  std::normal_distribution<double> normal(0.0, s);
  Vector x(1 << 16);
  for (Eigen::Index i = 0; i < x.size(); ++i) x(i) = normal(engine);
  WelchOptions o;
  o.segment_length = 512;
  const WelchEstimate w = WelchPsd(x, dt, o);
  EXPECT_EQ(w.psd.size(), 257);
  EXPECT_NEAR(w.omega(256), kPi / dt, 1e-9);          // Nyquist
  EXPECT_NEAR(w.omega(1), 2 * kPi / (512 * dt), 1e-12);
  EXPECT_EQ(w.segments, 255);                          // (65536 - 512) / 256 + 1
  // Hann at 50 % overlap: nu = 2K / (1 + 2 (1 - 1/K) 0.1667^2 ...) ~ 1.89 K.
  EXPECT_NEAR(w.dof / w.segments, 1.89, 0.02);
  int checked = 0;
  const int outside = OutsideBand(w, [&](double) { return dt * s * s; }, 0.99, &checked);
  EXPECT_LE(outside, checked / 20) << outside << " of " << checked;
  EXPECT_NEAR(w.psd.segment(1, 255).mean() / (dt * s * s), 1.0, 0.01);
  // Parseval: the integral of the two-sided PSD over (-pi/dt, pi/dt) / 2 pi is the variance.
  double integral = 0;
  for (Eigen::Index k = 0; k < w.psd.size(); ++k)
    integral += (k == 0 || k == 256 ? 0.5 : 1.0) * w.psd(k) * (w.omega(1) - w.omega(0));
  EXPECT_NEAR(2 * integral / (2 * kPi) / (s * s), 1.0, 0.01);
}

TEST(SpectralEstimation, SimulatedGaussMarkovPsdMatchesTheAnalyticalOne) {
  const double sigma = 0.8, beta = 1.0, dt = 0.01;
  const Matrix path = SamplePath(GaussMarkov(sigma, beta), Matrix::Constant(1, 1, sigma * sigma),
                                 dt, (1 << 18) - 1, 2026, 0);
  const Vector x = path.row(0).transpose();
  WelchOptions o;
  o.segment_length = 4096;
  const WelchEstimate w = WelchPsd(x, dt, o);
  int checked = 0;
  // Against the sampled (aliased) spectrum over the whole band.
  int outside =
      OutsideBand(w, [&](double om) { return GmSampledPsd(sigma, beta, dt, om); }, 0.99, &checked);
  EXPECT_LE(outside, checked / 20) << outside << " of " << checked;
  // Against the continuous Psi where aliasing is negligible (omega < 30 beta << pi / dt).
  int near_checked = 0, near_outside = 0;
  const double lo = ChiSquareQuantile(0.005, w.dof) / w.dof;
  const double hi = ChiSquareQuantile(0.995, w.dof) / w.dof;
  for (Eigen::Index k = 1; w.omega(k) < 30 * beta; ++k) {
    const double ratio = w.psd(k) / GmPsd(sigma, beta, w.omega(k));
    ++near_checked;
    if (ratio < lo || ratio > hi) ++near_outside;
  }
  EXPECT_GT(near_checked, 100);
  EXPECT_LE(near_outside, near_checked / 20 + 1) << near_outside << " of " << near_checked;
  // A wrong factor of 2 would put nearly every bin outside: the band is about +-25 %.
  EXPECT_LT(hi, 1.3);
}

TEST(SpectralEstimation, SimulatedGaussMarkovAutocorrelationInsideBartlettBands) {
  const double sigma = 1.3, beta = 2.0, dt = 0.01;
  const long long n = 1 << 18;
  const Matrix path = SamplePath(GaussMarkov(sigma, beta), Matrix::Constant(1, 1, sigma * sigma),
                                 dt, n - 1, 77, 1);
  const Vector x = path.row(0).transpose();
  const int max_lag = 300;  // 3 correlation times
  const Vector r = SampleAutocovariance(x, max_lag);
  // Variance: for AR(1), var(r_0) ~ 2 sigma^4 (1 + a^2) / ((1 - a^2) N).
  const double a = std::exp(-beta * dt);
  const double sd0 = sigma * sigma * std::sqrt(2 * (1 + a * a) / ((1 - a * a) * n));
  EXPECT_NEAR(r(0), GmPsi(sigma, beta, 0), 4 * sd0);
  // Normalized autocorrelation against e^{-beta tau} with Bartlett's variance: the AR(1) closed
  // form var = [(1 + a^2)(1 - a^{2k}) / (1 - a^2) - 2 k a^{2k}] / N.
  Vector rho_true(2000);
  for (int k = 0; k < rho_true.size(); ++k) rho_true(k) = std::pow(a, k);
  const Vector bartlett = BartlettVariance(rho_true, n);
  double worst = 0;
  for (int k = 1; k <= max_lag; ++k) {
    const double closed =
        ((1 + a * a) * (1 - std::pow(a, 2 * k)) / (1 - a * a) - 2 * k * std::pow(a, 2 * k)) / n;
    EXPECT_NEAR(bartlett(k), closed, 1e-6 * closed) << k;
    const double rho_hat = r(k) / r(0);
    worst = std::max(worst, std::fabs(rho_hat - GmPsi(sigma, beta, k * dt) / (sigma * sigma)) /
                                std::sqrt(closed));
  }
  // Lags are strongly correlated, so the largest of 300 standardized errors stays small.
  EXPECT_LT(worst, 4.0);
}

TEST(SpectralEstimation, BartlettWhiteNoiseAndAutocovarianceClosedForms) {
  Vector white = Vector::Zero(10);
  white(0) = 1;
  const Vector v = BartlettVariance(white, 1000);
  EXPECT_EQ(v(0), 0.0);
  for (int k = 1; k < 10; ++k) EXPECT_NEAR(v(k), 1e-3, 1e-15);
  // Autocovariance of a known short sequence, by hand: x = (1, 2, 3), m = 0 and m = 2.
  Vector x(3);
  x << 1, 2, 3;
  const Vector r = SampleAutocovariance(x, 2);
  EXPECT_DOUBLE_EQ(r(0), 14.0 / 3);
  EXPECT_DOUBLE_EQ(r(1), 8.0 / 3);
  EXPECT_DOUBLE_EQ(r(2), 3.0 / 3);
  const Vector rm = SampleAutocovariance(x, 1, true);
  EXPECT_DOUBLE_EQ(rm(0), 2.0 / 3);
  EXPECT_DOUBLE_EQ(rm(1), 0.0);
}

TEST(SpectralEstimation, BadInputThrows) {
  const Vector x = Vector::Ones(100);
  WelchOptions o;
  o.segment_length = 64;
  EXPECT_NO_THROW(WelchPsd(x, 0.1, o));
  EXPECT_THROW(WelchPsd(x, 0.0, o), std::invalid_argument);
  EXPECT_THROW(WelchPsd(x, NAN, o), std::invalid_argument);
  o.segment_length = 4;
  EXPECT_THROW(WelchPsd(x, 0.1, o), std::invalid_argument);
  o.segment_length = 128;
  EXPECT_THROW(WelchPsd(x, 0.1, o), std::invalid_argument);
  o.segment_length = 64;
  o.overlap = 1.0;
  EXPECT_THROW(WelchPsd(x, 0.1, o), std::invalid_argument);
  o.overlap = 0.5;
  Vector bad = x;
  bad(3) = INFINITY;
  EXPECT_THROW(WelchPsd(bad, 0.1, o), std::invalid_argument);
  EXPECT_THROW(SampleAutocovariance(x, 100), std::invalid_argument);
  EXPECT_THROW(SampleAutocovariance(x, -1), std::invalid_argument);
  EXPECT_THROW(SampleAutocovariance(bad, 3), std::invalid_argument);
  EXPECT_THROW(BartlettVariance(Vector(), 10), std::invalid_argument);
}

// Each invalid field: IsValid false with a reason naming it, WelchPsd() throws InputError
// "WelchOptions: <reason>".
TEST(SpectralEstimation, WelchOptionsIsValid) {
  std::string why = "unchanged";
  EXPECT_TRUE(WelchOptions{}.IsValid(&why));
  EXPECT_EQ(why, "unchanged");
  const auto expect_invalid = [](const WelchOptions& o, const std::string& field) {
    std::string reason;
    EXPECT_FALSE(o.IsValid(&reason)) << field;
    EXPECT_FALSE(o.IsValid(nullptr)) << field;
    EXPECT_EQ(reason.rfind(field, 0), 0u) << reason;
    try {
      (void)WelchPsd(Vector::Ones(1000), 0.1, o);
      ADD_FAILURE() << "no exception for " << field;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), "WelchOptions: " + reason);
    }
  };
  WelchOptions o;
  o.segment_length = 7;
  expect_invalid(o, "segment_length");
  o = {};
  o.overlap = -0.1;
  expect_invalid(o, "overlap");
  o.overlap = 1.0;
  expect_invalid(o, "overlap");
  o.overlap = NAN;
  expect_invalid(o, "overlap");
  o = {};
  o.segment_length = 8;
  o.overlap = 0.0;
  EXPECT_TRUE(o.IsValid(nullptr));  // the limits themselves are valid
}

}  // namespace
}  // namespace covprop
