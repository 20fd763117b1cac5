// Datasheet unit conversions against hand-computed values, and the Gauss–Markov Allan
// deviation against a numerical evaluation of its definition.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <stdexcept>

#include "covprop/models/shaping_filters.hpp"
#include "covprop/models/units.hpp"

namespace covprop::units {
namespace {

constexpr double kPiRef = 3.141592653589793238462643383279502884;

TEST(UnitsTest, AngleConversions) {
  EXPECT_DOUBLE_EQ(DegToRad(180.0), kPiRef);
  EXPECT_DOUBLE_EQ(DegPerSecondToRadPerSecond(1.0), kPiRef / 180.0);
  // 1 deg/h = pi/180 rad per 3600 s = 4.84813681109536e-6 rad/s.
  EXPECT_NEAR(DegPerHourToRadPerSecond(1.0), 4.84813681109536e-6, 1e-19);
  // 1 arcsec = 4.84813681109536e-6 rad as well.
  EXPECT_NEAR(ArcsecToRad(1.0), 4.84813681109536e-6, 1e-19);
}

TEST(UnitsTest, AccelerationAndScaleConversions) {
  EXPECT_DOUBLE_EQ(GToMetersPerSecondSquared(1.0), 9.80665);
  EXPECT_DOUBLE_EQ(MilliGToMetersPerSecondSquared(1.0), 9.80665e-3);
  EXPECT_DOUBLE_EQ(MicroGToMetersPerSecondSquared(50.0), 4.903325e-4);
  EXPECT_DOUBLE_EQ(PpmToUnitless(250.0), 2.5e-4);
}

TEST(UnitsTest, RandomWalkCoefficients) {
  // 1 deg/sqrt(h) = (pi/180) rad / sqrt(3600 s) = pi/180/60 rad/sqrt(s).
  EXPECT_DOUBLE_EQ(AngleRandomWalkToSI(1.0), kPiRef / 180.0 / 60.0);
  EXPECT_NEAR(AngleRandomWalkToSI(0.1), 2.908882086657216e-5, 1e-19);
  // 1 (deg/s)/sqrt(Hz) = pi/180 rad/sqrt(s); 60 (deg/h)/sqrt(Hz) = 1 deg/sqrt(h).
  EXPECT_DOUBLE_EQ(RateNoiseDensityToSI(1.0), kPiRef / 180.0);
  EXPECT_NEAR(DegPerHourPerSqrtHzToSI(60.0), AngleRandomWalkToSI(1.0), 1e-18);
  // 0.6 (m/s)/sqrt(h) = 0.6/60 (m/s)/sqrt(s) = 0.01 (m/s^2)/sqrt(Hz).
  EXPECT_DOUBLE_EQ(VelocityRandomWalkToSI(0.6), 0.01);
  // 100 ug/sqrt(Hz) = 100e-6 * 9.80665 (m/s^2)/sqrt(Hz).
  EXPECT_DOUBLE_EQ(MicroGPerSqrtHzToSI(100.0), 9.80665e-4);
  // 1 (deg/h)/sqrt(h) = 4.84813681109536e-6 / 60 (rad/s)/sqrt(s).
  EXPECT_NEAR(RateRandomWalkToSI(1.0), 4.84813681109536e-6 / 60.0, 1e-21);
  // 36 (m/s/h)/sqrt(h) = 0.01 m/s^2 per sqrt(h) = 0.01/60 (m/s^2)/sqrt(s).
  EXPECT_NEAR(AccelerationRandomWalkToSI(36.0), 0.01 / 60.0, 1e-18);
}

TEST(UnitsTest, RandomWalkFromArwGivesTheDatasheetSigmaAfterOneHour) {
  // An ARW of 0.2 deg/sqrt(h) means an angle sigma of 0.2 deg after one hour.
  const double arw = AngleRandomWalkToSI(0.2);
  const RandomWalk walk{RandomWalkQc(arw), 0.0};
  const double sigma_1h = std::sqrt(walk.Discrete(3600.0).Qd(0, 0));
  EXPECT_NEAR(sigma_1h, DegToRad(0.2), 1e-16);
  EXPECT_THROW(RandomWalkQc(std::nan("")), std::invalid_argument);
  // 0.15 deg/sqrt(h): Qc = (0.15 pi/180/60)^2 rad^2/s.
  EXPECT_NEAR(AngleRandomWalkQc(0.15), std::pow(0.15 * kPiRef / 180.0 / 60.0, 2), 1e-24);
}

TEST(UnitsTest, GaussMarkovQc) {
  EXPECT_DOUBLE_EQ(GaussMarkovQc(0.5, 10.0), 2.0 * 0.25 / 10.0);
  // x' = -x/tau + w with that Qc has steady variance Qc tau / 2 = sigma^2.
  EXPECT_DOUBLE_EQ(GaussMarkovQc(3.0, 7.0) * 7.0 / 2.0, 9.0);
  EXPECT_THROW(GaussMarkovQc(1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(GaussMarkovQc(-1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(GaussMarkovQc(1.0, std::nan("")), std::invalid_argument);
}

TEST(UnitsTest, BiasInstabilityConventions) {
  // sqrt(2 ln 2 / pi) by hand: ln 2 = 0.6931471805599453.
  EXPECT_NEAR(FlickerAllanFactor(), std::sqrt(2.0 * 0.6931471805599453 / kPiRef), 1e-16);
  EXPECT_NEAR(FlickerAllanFactor(), 0.6643, 1e-4);
  const double b = DegPerHourToRadPerSecond(1.0);
  EXPECT_NEAR(BiasInstabilityToGaussMarkovSigma(b), b / 0.66428, b * 1e-5);
  EXPECT_DOUBLE_EQ(BiasInstabilityToGaussMarkovSigma(b, BiasInstabilityConvention::kDirect), b);
  const double peak_sigma =
      BiasInstabilityToGaussMarkovSigma(b, BiasInstabilityConvention::kAllanPeak);
  // The Gauss–Markov process with that sigma has an Allan-deviation peak equal to b.
  EXPECT_NEAR(GaussMarkovAllanDeviation(peak_sigma, 100.0, 100.0 * GaussMarkovAllanPeakTime()), b,
              b * 1e-12);
  EXPECT_THROW(BiasInstabilityToGaussMarkovSigma(-1.0), std::invalid_argument);

  for (auto c : {BiasInstabilityConvention::kFlickerCoefficient, BiasInstabilityConvention::kDirect,
                 BiasInstabilityConvention::kAllanPeak}) {
    BiasInstabilityConvention parsed = BiasInstabilityConvention::kDirect;
    ASSERT_TRUE(FromString(ToString(c), &parsed));
    EXPECT_EQ(parsed, c);
  }
  BiasInstabilityConvention parsed;
  EXPECT_FALSE(FromString("floor", &parsed));
}

/// Allan variance from its definition for a stationary process of autocorrelation psi:
/// sigma_A^2(T) = Var(ybar) - Cov(ybar_0, ybar_1), with the averages over T,
/// Var = (1/T^2) int_{-T}^{T} (T - |u|) psi(u) du, Cov = (1/T^2) int_{-T}^{T} (T - |u|)
/// psi(u + T) du. Composite 5-point Gauss–Legendre.
double AllanFromDefinition(const std::function<double(double)>& psi, double T) {
  const double x[5] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831,
                       0.9061798459386640};
  const double w[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889,
                       0.4786286704993665, 0.2369268850561891};
  const int pieces = 2000;  // on [0, T]; the integrand's kink sits at u = 0
  double var = 0, cov = 0;
  const double h = T / pieces;
  for (int p = 0; p < pieces; ++p)
    for (int i = 0; i < 5; ++i) {
      const double u = (p + 0.5) * h + 0.5 * h * x[i];
      const double wt = 0.5 * h * w[i] * (T - u);
      var += 2.0 * wt * psi(u);
      cov += wt * (psi(u + T) + psi(-u + T));
    }
  return (var - cov) / (T * T);
}

TEST(UnitsTest, GaussMarkovAllanDeviationMatchesItsDefinition) {
  const double sigma = 0.7, tau = 3.0;
  auto psi = [&](double u) { return sigma * sigma * std::exp(-std::abs(u) / tau); };
  for (double T : {0.01, 0.3, 1.0, 3.0, 5.7, 30.0, 400.0}) {
    const double ref = std::sqrt(AllanFromDefinition(psi, T));
    EXPECT_NEAR(GaussMarkovAllanDeviation(sigma, tau, T), ref, 1e-9 * ref) << "T = " << T;
  }
  // The peak ratio/time are a maximum of sigma_A(T)/sigma.
  const double xp = GaussMarkovAllanPeakTime(), vp = GaussMarkovAllanPeakRatio();
  EXPECT_NEAR(vp, GaussMarkovAllanDeviation(1.0, 1.0, xp), 1e-15);
  EXPECT_GT(vp, GaussMarkovAllanDeviation(1.0, 1.0, xp * 1.01));
  EXPECT_GT(vp, GaussMarkovAllanDeviation(1.0, 1.0, xp * 0.99));
  // IEEE Std 952 Annex C quotes the peak as 0.437 sqrt(Qc tau) at T = 1.89 tau; with
  // Qc = 2 sigma^2 / tau that is 0.437 sqrt(2) sigma = 0.618 sigma (three digits).
  EXPECT_NEAR(vp, 0.437 * std::sqrt(2.0), 1e-3);
  EXPECT_NEAR(xp, 1.89, 5e-3);
  EXPECT_THROW(GaussMarkovAllanDeviation(1.0, 1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(GaussMarkovAllanDeviation(1.0, -1.0, 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace covprop::units
