// Theoretical Allan variance: closed forms (white noise, rate random walk, Gauss–Markov,
// sinusoid, random ramp, sums) and a second derivation by the PSD integral
// AVAR(tau) = 4 int_0^inf Psi(2 pi f) sin^4(pi f tau)/(pi f tau)^2 df (docs/allan.md#theory).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "covprop/analysis/allan_theory.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/models/shaping_filters.hpp"
#include "covprop/models/units.hpp"

namespace covprop {
namespace {

const std::vector<double> kTaus = {1e-3, 0.01, 0.37, 1.0, 4.2, 30.0, 250.0, 1e4};

AllanTheorySummary OfFilter(const ShapingFilter& f, const std::vector<double>& tau = kTaus) {
  const LinearModel m = ToLinearModel(f, "b");
  return TheoreticalAllanVariance(m, InitialCovariance(f), "b.y", tau);
}

void ExpectRelative(const std::vector<double>& got, const std::function<double(double)>& want,
                    const std::vector<double>& tau, double tol) {
  ASSERT_EQ(got.size(), tau.size());
  for (size_t i = 0; i < tau.size(); ++i) {
    const double w = want(tau[i]);
    EXPECT_NEAR(got[i], w, tol * std::abs(w)) << "tau = " << tau[i];
  }
}

// Gauss–Markov closed form (integrating sigma^2 e^{-|s|/tc} over the two windows),
// 2 sigma^2 tc / T [1 - (tc / 2T)(3 - 4 e^-a + e^-2a)], a = T / tc; below a = 0.5 its Taylor
// series (long double), since the bracket cancels to O(a^2).
double GaussMarkovAvar(double sigma, double tc, double T) {
  const long double a = T / tc;
  long double f;
  if (a >= 0.5L) {
    f = 1.0L - (3.0L - 4.0L * std::exp(-a) + std::exp(-2.0L * a)) / (2.0L * a);
  } else {
    // f = -sum_{k>=3} (-1)^k (2^k - 4) a^(k-1) / (2 k!)
    f = 0.0L;
    long double fact = 2.0L, pw = a;
    for (int k = 3; k < 40; ++k) {
      fact *= k;
      pw *= a;
      f -= ((k % 2 == 0) ? 1.0L : -1.0L) * (std::ldexp(1.0L, k) - 4.0L) * pw / (2.0L * fact);
    }
  }
  return static_cast<double>(2.0L * sigma * sigma * tc / T * f);
}

TEST(AllanTheory, WhiteNoiseIsQOverTau) {
  const AllanTheorySummary s = OfFilter(WhiteNoise{2.5e-3});
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ExpectRelative(s.avar, [](double t) { return 2.5e-3 / t; }, kTaus, 1e-10);
}

TEST(AllanTheory, RateRandomWalkIsQTauOverThree) {
  const AllanTheorySummary s = OfFilter(RandomWalk{7e-6, 0.3});
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ExpectRelative(s.avar, [](double t) { return 7e-6 * t / 3.0; }, kTaus, 1e-10);
}

TEST(AllanTheory, GaussMarkovClosedForm) {
  for (double tc : {0.05, 3.0, 600.0}) {
    const AllanTheorySummary s = OfFilter(FirstOrderGaussMarkov{0.02, tc});
    ASSERT_EQ(s.status, Status::kSuccess) << s.message;
    ExpectRelative(s.avar, [&](double t) { return GaussMarkovAvar(0.02, tc, t); }, kTaus, 1e-10);
    // The datasheet helper of units.hpp agrees too.
    for (size_t i = 0; i < kTaus.size(); ++i)
      if (kTaus[i] >= 0.5 * tc)  // the helper uses the closed form as printed
        EXPECT_NEAR(std::sqrt(s.avar[i]), units::GaussMarkovAllanDeviation(0.02, tc, kTaus[i]),
                  1e-9 * std::sqrt(s.avar[i]));
  }
}

TEST(AllanTheory, GaussMarkovFromZeroInitialCovarianceReachesTheStationaryValue) {
  const FirstOrderGaussMarkov f{0.02, 5.0};
  const LinearModel m = ToLinearModel(f, "b");
  const AllanTheorySummary s = TheoreticalAllanVariance(m, Matrix::Zero(1, 1), "b.y", kTaus);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ExpectRelative(s.avar, [&](double t) { return GaussMarkovAvar(0.02, 5.0, t); }, kTaus, 1e-10);
}

// Closed form of a random-phase sinusoid of rms sigma (amplitude sigma sqrt 2), derived twice
// in docs/allan.md#theory (second difference of theta; PSD integral of the spectral lines).
TEST(AllanTheory, SinusoidClosedForm) {
  const double sigma = 0.3, w0 = 2.0;
  const std::vector<double> tau = {0.01, 0.5, 1.0, 2.9, 7.0, 100.0};
  const AllanTheorySummary s = OfFilter(Sinusoid{sigma, w0}, tau);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ExpectRelative(s.avar, [&](double t) {
    const double x = w0 * t / 2.0;
    return 2.0 * sigma * sigma * std::pow(std::sin(x), 4) / (x * x);
  }, tau, 1e-10);
}

TEST(AllanTheory, RandomRampIsRateSquaredTauSquaredOverTwo) {
  const AllanTheorySummary s = OfFilter(RandomRamp{0.0, 2.0, 1.5e-3});
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ExpectRelative(s.avar, [](double t) { return 1.5e-3 * 1.5e-3 * t * t / 2.0; }, kTaus, 1e-10);
}

TEST(AllanTheory, RandomConstantHasNone) {
  const AllanTheorySummary s = OfFilter(RandomConstant{3.0});
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  for (double a : s.avar) EXPECT_LE(std::abs(a), 1e-25);
}

TEST(AllanTheory, IndependentProcessesAdd) {
  // y = white + rate random walk + Gauss–Markov + sinusoid + ramp, stacked independently.
  LinearModel m = ToLinearModel(WhiteNoise{1e-4}, "wn");
  const std::vector<ShapingFilter> parts = {RandomWalk{2e-7}, FirstOrderGaussMarkov{1e-3, 40.0},
                                            Sinusoid{1e-3, 0.7}, RandomRamp{0.0, 0.0, 1e-5}};
  Matrix P0 = Matrix::Zero(0, 0);
  int k = 0;
  for (const ShapingFilter& f : parts) {
    m = Stack(m, ToLinearModel(f, "p" + std::to_string(k++)));
    const Matrix Pi = InitialCovariance(f);
    Matrix P = Matrix::Zero(P0.rows() + Pi.rows(), P0.rows() + Pi.rows());
    P.topLeftCorner(P0.rows(), P0.rows()) = P0;
    P.bottomRightCorner(Pi.rows(), Pi.rows()) = Pi;
    P0 = P;
  }
  const Vector h = m.H.colwise().sum().transpose();  // y = sum of every part's output
  const double r = m.R(0, 0);
  const AllanTheorySummary s = TheoreticalAllanVariance(m, P0, h, r, kTaus);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ExpectRelative(s.avar, [](double t) {
    const double x = 0.7 * t / 2.0;
    return 1e-4 / t + 2e-7 * t / 3.0 + GaussMarkovAvar(1e-3, 40.0, t) +
           2e-6 * std::pow(std::sin(x), 4) / (x * x) + 1e-10 * t * t / 2.0;
  }, kTaus, 1e-10);
}

// Gauss–Legendre nodes on [-1, 1] (Newton on P_n).
void GaussLegendre(int n, std::vector<double>* x, std::vector<double>* w) {
  x->resize(n);
  w->resize(n);
  for (int i = 0; i < n; ++i) {
    double z = std::cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 0.0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1.0, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (z * p1 - p0) / (z * z - 1.0);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    (*x)[i] = z;
    (*w)[i] = 2.0 / ((1.0 - z * z) * dp * dp);
  }
}

// 16-point Gauss–Legendre rule on [a, b].
double Panel(const std::function<double(double)>& fn, double a, double b) {
  static std::vector<double> gx, gw;
  if (gx.empty()) GaussLegendre(16, &gx, &gw);
  double sum = 0.0;
  for (size_t i = 0; i < gx.size(); ++i) sum += gw[i] * fn(a + 0.5 * (b - a) * (gx[i] + 1.0));
  return 0.5 * (b - a) * sum;
}

// Adaptive bisection until the panel and its halves agree to `tol` (absolute, or rounding):
// the panels shrink to the width of a resonance or corner wherever the integrand has one.
double Adaptive(const std::function<double(double)>& fn, double a, double b, double whole,
                double tol, int depth = 0) {
  const double mid = 0.5 * (a + b);
  const double left = Panel(fn, a, mid), right = Panel(fn, mid, b);
  const double diff = std::abs(left + right - whole);
  if (diff <= tol || diff <= 1e-14 * std::abs(whole) || depth >= 30) return left + right;
  return Adaptive(fn, a, mid, left, tol, depth + 1) + Adaptive(fn, mid, b, right, tol, depth + 1);
}

// AVAR from the PSD: (4 / (pi tau)) int_0^inf Psi(2 x / tau) sin^4 x / x^2 dx. Panels of
// pi/2 (the oscillation of sin^4) refined adaptively up to X; beyond X, sin^4 is replaced by
// its mean 3/8 (the oscillating rest integrates to O(Psi(2X/tau)/X^2), below 1e-12 of the
// total here) and x = X/u maps the tail onto (0, 1].
double AvarFromPsd(const std::function<double(double)>& psd, double tau) {
  const double X = 1e4, width = M_PI / 2.0;
  auto fn = [&](double x) {
    const double s = std::sin(x);
    return psd(2.0 * x / tau) * s * s * s * s / (x * x);
  };
  double rough = 0.0;
  for (double a = 0.0; a < X; a += width) rough += Panel(fn, a, a + width);
  const double tol = 1e-13 * rough * width / X;  // summed over the panels: 1e-13 of the total
  double sum = 0.0;
  for (double a = 0.0; a < X; a += width)
    sum += Adaptive(fn, a, a + width, Panel(fn, a, a + width), tol);
  auto tail = [&](double u) { return u == 0.0 ? 0.0 : 0.375 * psd(2.0 * X / (u * tau)) / X; };
  for (int k = 0; k < 8; ++k) sum += Panel(tail, k / 8.0, (k + 1) / 8.0);
  return 4.0 / (M_PI * tau) * sum;
}

TEST(AllanTheory, AgreesWithThePsdIntegral) {
  const std::vector<ShapingFilter> filters = {
      FirstOrderGaussMarkov{0.5, 2.0}, SecondOrderGaussMarkov::FromSigma(0.4, 3.0, 0.3),
      SecondOrderGaussMarkov::FromSigma(0.4, 0.5, 1.7), DrydenSecondOrder{1.0, 300.0, 60.0}};
  const std::vector<double> tau = {0.05, 0.4, 1.0, 3.0, 12.0};
  for (const ShapingFilter& f : filters) {
    const AllanTheorySummary s = OfFilter(f, tau);
    ASSERT_EQ(s.status, Status::kSuccess) << s.message;
    for (size_t i = 0; i < tau.size(); ++i) {
      const double q = AvarFromPsd([&](double w) { return PowerSpectralDensity(f, w); }, tau[i]);
      EXPECT_NEAR(s.avar[i], q, 1e-10 * q) << TypeName(f) << " tau " << tau[i];
    }
  }
}

TEST(AllanTheory, SinusoidWithoutRandomPhaseIsNotStationary) {
  // P0 = diag(sigma^2, 0) (a cosine of random amplitude, fixed phase): the second difference's
  // variance oscillates with t, so no tau but those where g vanishes has a stationary value.
  const Sinusoid f{0.3, 2.0};
  const LinearModel m = ToLinearModel(f, "b");
  Matrix P0 = Matrix::Zero(2, 2);
  P0(0, 0) = 0.09;
  const AllanTheorySummary s = TheoreticalAllanVariance(m, P0, "b.y", {0.5, 1.0, 7.0});
  EXPECT_EQ(s.status, Status::kNotApplicable);
  for (double a : s.avar) EXPECT_TRUE(std::isnan(a));
  // Its stationary P0 with a stable Gauss–Markov stacked beside it is fine.
  const LinearModel both = Stack(m, ToLinearModel(FirstOrderGaussMarkov{0.1, 3.0}, "gm"));
  Matrix Pb = Matrix::Zero(3, 3);
  Pb.topLeftCorner(2, 2) = InitialCovariance(f);
  Pb(2, 2) = 0.01;
  const Vector h = both.H.colwise().sum().transpose();
  const AllanTheorySummary t = TheoreticalAllanVariance(both, Pb, h, 0.0, {0.5, 7.0});
  ASSERT_EQ(t.status, Status::kSuccess) << t.message;
  for (size_t i = 0; i < 2; ++i) {
    const double tau = t.tau[i], x = tau;  // w0 tau / 2 with w0 = 2
    const double want = 2.0 * 0.09 * std::pow(std::sin(x), 4) / (x * x) +
                        GaussMarkovAvar(0.1, 3.0, tau);
    EXPECT_NEAR(t.avar[i], want, 1e-10 * want);
  }
}

TEST(AllanTheory, RampOfRandomWalkSlopeIsNotStationary) {
  const AllanTheorySummary s = OfFilter(RandomRamp{1e-6, 0.0, 0.0}, {1.0, 10.0});
  EXPECT_EQ(s.status, Status::kNotApplicable);
  EXPECT_FALSE(s.message.empty());
  for (double a : s.avar) EXPECT_TRUE(std::isnan(a));
}

TEST(AllanTheory, BadInputIsInputError) {
  const LinearModel m = ToLinearModel(FirstOrderGaussMarkov{1.0, 1.0}, "b");
  const Matrix P = Matrix::Identity(1, 1);
  EXPECT_THROW(TheoreticalAllanVariance(m, P, "nope", kTaus), InputError);
  EXPECT_THROW(TheoreticalAllanVariance(m, Matrix::Identity(2, 2), "b.y", kTaus), InputError);
  EXPECT_THROW(TheoreticalAllanVariance(m, P, "b.y", {1.0, -1.0}), InputError);
  EXPECT_THROW(TheoreticalAllanVariance(m, P, "b.y", {}), InputError);
  EXPECT_THROW(TheoreticalAllanVariance(m, P, Vector::Ones(1), -1.0, kTaus), InputError);
  AllanTheoryOptions o;
  o.tolerance = 0.0;
  EXPECT_THROW(TheoreticalAllanVariance(m, P, "b.y", kTaus, o), InputError);
  EXPECT_THROW(LogTauGrid(1.0, 0.5, 3), InputError);
  EXPECT_THROW(LogTauGrid(1.0, 1.0, 3), InputError);
}

TEST(AllanTheory, LogGridEndsExactly) {
  const std::vector<double> t = LogTauGrid(0.01, 1000.0, 6);
  ASSERT_EQ(t.size(), 6u);
  EXPECT_EQ(t.front(), 0.01);
  EXPECT_EQ(t.back(), 1000.0);
  EXPECT_NEAR(t[2], 1.0, 1e-14);
}

}  // namespace
}  // namespace covprop
