// Allan-model fit: closed forms equal the exact theory of the model the fit builds; the fit
// recovers known parameters of simulated data (white + Gauss–Markov + rate random walk, 3 h at
// 100 Hz, the library's sampler) within its uncertainties; the YAML block loads and
// reproduces the curve; bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "covprop/analysis/allan_data.hpp"
#include "covprop/analysis/allan_fit.hpp"
#include "covprop/analysis/allan_theory.hpp"
#include "covprop/core/error.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/models/shaping_filters.hpp"
#include "test_allan_support.hpp"

namespace covprop {
namespace {

using K = AllanTerm::Kind;

const std::vector<double> kTaus = {1e-3, 0.02, 0.5, 3.0, 40.0, 700.0, 1e4};

std::vector<AllanTerm> Truth() {
  return {{K::kWhite, {8.46e-10}, {}},
          {K::kGaussMarkov, {2.4e-5, 100.0}, {}},
          {K::kRateRandomWalk, {6.5e-13}, {}}};
}

TEST(AllanFit, ClosedFormsEqualTheTheoryOfTheFittedModel) {
  std::vector<AllanTerm> terms = Truth();
  terms.push_back({K::kGaussMarkov, {1e-5, 0.3}, {}});
  terms.push_back({K::kRamp, {1e-7}, {}});
  Matrix P0;
  const LinearModel m = FittedAllanModel(terms, "gyro_x", &P0);
  const AllanTheorySummary th = TheoreticalAllanVariance(m, P0, "gyro_x", kTaus);
  ASSERT_EQ(th.status, Status::kSuccess) << th.message;
  for (size_t i = 0; i < kTaus.size(); ++i) {
    const double v = AllanModelVariance(terms, kTaus[i]);
    EXPECT_NEAR(th.avar[i], v, 1e-10 * v) << kTaus[i];
  }
  // Quantization: 3 Q^2 / tau^2 and no linear model.
  std::vector<std::string> warnings;
  FittedAllanModel({{K::kQuantization, {2e-6}, {}}}, "q", &P0, &warnings);
  EXPECT_EQ(warnings.size(), 1u);
  EXPECT_DOUBLE_EQ(AllanModelVariance({{K::kQuantization, {2e-6}, {}}}, 0.1), 3.0 * 4e-12 / 0.01);
}

AllanDataSummary Simulated(std::uint64_t seed, const std::vector<AllanTerm>& truth = Truth()) {
  Matrix P0;
  const LinearModel m = FittedAllanModel(truth, "y", &P0);
  const double dt = 0.01;
  const long long steps = 3 * 3600 * 100;
  const Matrix inc = PhaseIncrements(m, P0, m.H.row(0).transpose(), m.R(0, 0), dt, steps, seed, 0);
  AllanDataOptions o;
  o.rate = 100.0;
  o.kind = AllanSampleKind::kIncrement;
  return OverlappingAllanVariance(*AllanMatrixSource(inc), o);
}

// Three seeds here; the 100-seed coverage measurement is in docs/allan.md#fit.
TEST(AllanFit, RecoversKnownParameters) {
  const std::vector<AllanTerm> truth = Truth();
  for (std::uint64_t seed : {1, 2, 3}) {
    const AllanDataSummary data = Simulated(seed);
    const AllanFitSummary fit = FitAllanModel(data, 0, ParseAllanModelKind("gyro"));
    ASSERT_EQ(fit.status, Status::kSuccess) << fit.message;
    ASSERT_EQ(fit.terms.size(), 3u);
    for (size_t t = 0; t < truth.size(); ++t)
      for (size_t k = 0; k < truth[t].value.size(); ++k) {
        const double got = fit.terms[t].value[k], sd = fit.terms[t].uncertainty[k];
        EXPECT_GT(sd, 0.0) << "seed " << seed << " " << ToString(truth[t].kind) << " " << got;
        // 3 h resolve white noise and the Gauss–Markov term well, the rate random walk (which
        // dominates only the last octaves) to about its own size.
        const bool rrw = truth[t].kind == K::kRateRandomWalk;
        EXPECT_LT(sd, (rrw ? 1.0 : 0.5) * truth[t].value[k])
            << "seed " << seed << " " << ToString(truth[t].kind) << " " << got;
        EXPECT_NEAR(got, truth[t].value[k], 3.0 * sd)
            << "seed " << seed << " term " << ToString(truth[t].kind) << " parameter " << k;
        // The 3-sigma profile-likelihood interval holds the fit and the truth; for the white
        // noise (ln AVAR linear in ln q) it is the linearized exp(+-3 sd/q) to a few %.
        const double lo = fit.terms[t].lower[k], hi = fit.terms[t].upper[k];
        EXPECT_LT(lo, got);
        EXPECT_GT(hi, got);
        EXPECT_LE(lo, truth[t].value[k]) << "seed " << seed << " " << ToString(truth[t].kind);
        EXPECT_GE(hi, truth[t].value[k]) << "seed " << seed << " " << ToString(truth[t].kind);
        if (truth[t].kind == K::kWhite) {
          EXPECT_NEAR(std::log(hi / got), 3.0 * sd / got, 0.05 * 3.0 * sd / got);
          EXPECT_NEAR(std::log(got / lo), 3.0 * sd / got, 0.05 * 3.0 * sd / got);
        }
      }
    EXPECT_LT(fit.reduced_chi2, 3.0);  // generalized least squares: about 1
    EXPECT_GT(fit.inside_fraction, 0.5);
  }
}

TEST(AllanFit, ATermTheDataDoNotHoldGetsAOneSidedBound) {
  // White noise and a Gauss–Markov drift, no rate random walk, fitted with the gyro preset:
  // the rate random walk's interval starts at 0 (the truth) and ends where it would show in the
  // last octaves, within a factor 30 of the data's Allan variance at the largest tau.
  const std::vector<AllanTerm> truth = {Truth()[0], Truth()[1]};
  const AllanDataSummary data = Simulated(7, truth);
  const AllanFitSummary fit = FitAllanModel(data, 0, ParseAllanModelKind("gyro"));
  ASSERT_EQ(fit.status, Status::kSuccess) << fit.message;
  const AllanTerm& rrw = fit.terms.at(2);
  ASSERT_EQ(rrw.kind, K::kRateRandomWalk);
  EXPECT_EQ(rrw.lower.at(0), 0.0);
  ASSERT_TRUE(std::isfinite(rrw.upper.at(0)));
  const double shown = rrw.upper[0] * data.tau.back() / 3.0, avar = data.avar[0].back();
  EXPECT_GT(shown, avar / 30.0);
  EXPECT_LT(shown, avar * 30.0);
  EXPECT_NE(FittedAllanModelYaml(fit, "g", "rad/s").find("[0, "), std::string::npos);
}

// A tactical gyro whose rate random walk is weakly resolved in 3 h: ARW 0.12 deg/sqrt(h), a
// 3 deg/h Gauss–Markov bias of 100 s, RRW 3 deg/h/sqrt(h) (docs/allan.md#fit, the weak-RRW study).
std::vector<AllanTerm> WeakRrwTruth() {
  return {{K::kWhite, {1.218e-9}, {}},
          {K::kGaussMarkov, {1.454e-5, 100.0}, {}},
          {K::kRateRandomWalk, {5.88e-14}, {}}};
}

void ExpectTruthInsideIntervals(const AllanFitSummary& fit, const std::vector<AllanTerm>& truth,
                                const std::string& what) {
  ASSERT_EQ(fit.terms.size(), truth.size()) << what;
  for (size_t t = 0; t < truth.size(); ++t)
    for (size_t k = 0; k < truth[t].value.size(); ++k) {
      EXPECT_LE(fit.terms[t].lower.at(k), truth[t].value[k]) << what << " " << ToString(truth[t].kind) << k;
      EXPECT_GE(fit.terms[t].upper.at(k), truth[t].value[k]) << what << " " << ToString(truth[t].kind) << k;
    }
}

// A navigation-grade gyro: ARW 0.003 deg/sqrt(h), a 0.01 deg/h Gauss–Markov bias of 300 s,
// RRW 0.03 deg/h/sqrt(h) (in rad and s).
std::vector<AllanTerm> NavigationGradeGyro() {
  return {{K::kWhite, {7.6e-13}, {}},
          {K::kGaussMarkov, {4.85e-8, 300.0}, {}},
          {K::kRateRandomWalk, {5.9e-18}, {}}};
}

TEST(AllanFit, CorrelationTimeStaysInsideTheDataTauRange) {
  // A navigation-grade gyro (ARW 0.003 deg/sqrt(h), a 0.01 deg/h Gauss–Markov bias of 300 s,
  // RRW 0.03 deg/h/sqrt(h)), seed 19: the fit used to collapse the correlation time to 6e-4 s
  // (below the first tau, 0.01 s, where the term is white noise) with sigma 100 times the
  // truth, trading it against the white noise, whose truth fell outside its interval.
  const std::vector<AllanTerm> truth = NavigationGradeGyro();
  const AllanDataSummary data = Simulated(19, truth);
  const AllanFitSummary fit = FitAllanModel(data, 0, ParseAllanModelKind("gyro"));
  ASSERT_EQ(fit.status, Status::kSuccess) << fit.message;
  EXPECT_GE(fit.terms.at(1).value.at(1), data.tau.front() * (1 - 1e-12));
  EXPECT_LE(fit.terms.at(1).value.at(1), data.tau.back() * (1 + 1e-12));
  EXPECT_GE(fit.terms.at(1).lower.at(1), data.tau.front() * (1 - 1e-12));
  EXPECT_LE(fit.terms.at(1).upper.at(1), data.tau.back() * (1 + 1e-12));
  ExpectTruthInsideIntervals(fit, truth, "seed 19");
}

TEST(AllanFit, ATermFittedZeroLeavesTheWeightsFinite) {
  // The navigation-grade gyro of the test above, seed 5: the start leaves the Gauss–Markov term
  // out (sigma = tau_c = 0). Its 0/0 spectrum made the correlation matrix of the tau points NaN,
  // and the fit reported success with chi2 = inf and no intervals. Now the term is left out of
  // the matrix, chi2 is that of a good fit, and the rate random walk's truth is inside.
  const std::vector<AllanTerm> truth = NavigationGradeGyro();
  const AllanDataSummary data = Simulated(5, truth);
  const AllanFitSummary fit = FitAllanModel(data, 0, ParseAllanModelKind("gyro"));
  ASSERT_EQ(fit.status, Status::kSuccess) << fit.message;
  EXPECT_TRUE(std::isfinite(fit.chi2));
  EXPECT_LT(fit.reduced_chi2, 3.0);
  ExpectTruthInsideIntervals(fit, truth, "seed 5");
  EXPECT_TRUE(std::isfinite(fit.terms.at(0).upper.at(0)));
}

TEST(AllanFit, WeakRateRandomWalkKeepsAnHonestUpperBound) {
  // Seed 4 of the weak-RRW study: the rate random walk is not resolved (fitted 0). Its profile
  // used to end at 5 % of the truth: warm-started along the path, the minimizer collapsed the
  // Gauss–Markov term and overstated the cost. The truth must lie inside the one-sided bound.
  const std::vector<AllanTerm> truth = WeakRrwTruth();
  const AllanDataSummary data = Simulated(4, truth);
  const AllanFitSummary fit = FitAllanModel(data, 0, ParseAllanModelKind("gyro"));
  ASSERT_EQ(fit.status, Status::kSuccess) << fit.message;
  EXPECT_EQ(fit.terms.at(2).lower.at(0), 0.0);
  ExpectTruthInsideIntervals(fit, truth, "seed 4");
}

// Exact relative covariance of overlapping estimates at factors ma, mb from N samples of white
// noise: z^a_i = sum_p ca_p y_{i+p}, ca = (-1 x ma, +1 x ma); Cov(z^a_i, z^b_j) = c(i - j) with
// c(d) = sum_p ca_p cb_{p+d}; Cov(mean z_a^2, mean z_b^2) = 2 / (Ma Mb) sum_{i,j} c(i - j)^2,
// divided by E z_a^2 E z_b^2 = 4 ma mb.
double ExactWhiteCovariance(int ma, int mb, long long N) {
  const long long Ma = N - 2 * ma, Mb = N - 2 * mb;
  auto kernel = [](int m, int p) { return p < 0 || p >= 2 * m ? 0.0 : (p < m ? -1.0 : 1.0); };
  double sum = 0.0;
  for (int d = -(2 * ma - 1); d <= 2 * mb - 1; ++d) {
    double c = 0.0;
    for (int q = 0; q < 2 * ma; ++q) c += kernel(ma, q) * kernel(mb, q + d);
    // pairs (i, j = i - d) with 0 <= i < Ma, 0 <= j < Mb
    const long long lo = std::max(0LL, static_cast<long long>(d)),
                    hi = std::min(Ma, Mb + d);
    if (hi > lo) sum += static_cast<double>(hi - lo) * c * c;
  }
  return 2.0 * sum / (static_cast<double>(Ma) * Mb) / (4.0 * ma * mb);
}

TEST(AllanFit, EstimateCovarianceOfWhiteNoiseMatchesTheExactDiscreteValue) {
  const long long N = 200000;
  const double tau0 = 0.01;
  const std::vector<int> ms = {4, 8, 16, 64, 256};
  std::vector<double> tau;
  for (int m : ms) tau.push_back(m * tau0);
  const Matrix C = AllanEstimateCovariance({{K::kWhite, {3e-7}, {}}}, tau, tau0, N);
  for (size_t a = 0; a < ms.size(); ++a)
    for (size_t b = 0; b < ms.size(); ++b) {
      const double want = ExactWhiteCovariance(std::min(ms[a], ms[b]), std::max(ms[a], ms[b]), N);
      // The continuous-time formula differs from the sampled estimator by O(1/m^2) (the
      // 4m^2 / (4m^2 + 5) of the white-noise EDF: 7 % at m = 4).
      const double m = std::min(ms[a], ms[b]);
      EXPECT_NEAR(C(a, b), want, (0.01 + 1.25 / (m * m)) * want)
          << ms[a] << " " << ms[b];
    }
  // The octave neighbours are strongly correlated, which is why the fit uses this matrix.
  EXPECT_GT(C(1, 2) / std::sqrt(C(1, 1) * C(2, 2)), 0.3);
  EXPECT_THROW(AllanEstimateCovariance({{K::kWhite, {1.0}, {}}}, {0.001}, tau0, N), InputError);
}

TEST(AllanFit, YamlBlockLoadsAndReproducesTheCurve) {
  AllanFitSummary fit;
  fit.terms = Truth();
  for (auto& t : fit.terms) t.uncertainty.assign(t.value.size(), 0.0);
  const std::string yaml = FittedAllanModelYaml(fit, "gyro_x", "rad/s");
  const LoadedModel lm = LoadModelString(yaml, "fitted.yaml");
  const AllanTheorySummary th = TheoreticalAllanVariance(lm.model, lm.P0, "gyro_x", kTaus);
  ASSERT_EQ(th.status, Status::kSuccess) << th.message;
  for (size_t i = 0; i < kTaus.size(); ++i) {
    const double v = AllanModelVariance(fit.terms, kTaus[i]);
    EXPECT_NEAR(th.avar[i], v, 1e-8 * v) << yaml;  // 10 significant digits in the file
  }
  EXPECT_NE(yaml.find("deg/sqrt(h)"), std::string::npos);
}

TEST(AllanFit, BadInput) {
  EXPECT_THROW(ParseAllanModelKind("white,pink"), InputError);
  EXPECT_THROW(ParseAllanModelKind("white,white"), InputError);
  EXPECT_THROW(ParseAllanModelKind(""), InputError);
  AllanDataSummary few;
  few.tau = {1.0, 2.0, 4.0};
  few.avar = {{1.0, 0.5, 0.25}};
  few.edf = few.lower = few.upper = few.avar;
  EXPECT_THROW(FitAllanModel(few, 0, ParseAllanModelKind("gyro")), InputError);
  EXPECT_THROW(FitAllanModel(few, 1, ParseAllanModelKind("white")), InputError);
}

}  // namespace
}  // namespace covprop
