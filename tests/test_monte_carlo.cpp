// Monte Carlo validation (solvers/monte_carlo.hpp): distribution functions against closed forms,
// exact sums, square-root factors, ensemble statistics of models with known covariance,
// bitwise reproducibility over thread counts, exact shard merging, and error paths.
// Fixed seeds: every statistical assertion is deterministic (and would fail for a wrong Qd,
// P0 factor or propagation, which move the ensemble far outside its chi-square bounds).

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/analysis/monte_carlo.hpp"

namespace covprop {
namespace {

LinearModel Model(const Matrix& F, const Matrix& G, const Matrix& Qc) {
  LinearModel m;
  std::vector<std::string> names;
  for (Eigen::Index i = 0; i < F.rows(); ++i) names.push_back("s" + std::to_string(i));
  m.states.AddBlock("x", names);
  m.F = F;
  m.G = G;
  m.Qc = Qc;
  for (Eigen::Index j = 0; j < G.cols(); ++j) m.noise_names.push_back("w" + std::to_string(j));
  m.H = Matrix::Zero(0, F.rows());
  m.R = Matrix::Zero(0, 0);
  return m;
}

// First-order Gauss–Markov: dx/dt = -beta x + w, Qc = 2 sigma^2 beta: stationary variance sigma^2.
LinearModel GaussMarkov(double sigma, double beta) {
  return Model(Matrix::Constant(1, 1, -beta), Matrix::Ones(1, 1),
               Matrix::Constant(1, 1, 2 * sigma * sigma * beta));
}

// Seed Example 4.9 resonator: F = [0 1; -(w^2 + 1/tau^2) -2/tau], G Qc G^T = diag(0, q).
LinearModel Resonator() {
  const double wr = 2, td = 5, q = 0.3;
  Matrix F(2, 2);
  F << 0, 1, -(wr * wr + 1 / (td * td)), -2 / td;
  Matrix G(2, 1);
  G << 0, 1;
  return Model(F, G, Matrix::Constant(1, 1, q));
}

TEST(MonteCarloDistributions, ChiSquareAgainstClosedForms) {
  // dof 2: the exponential distribution, x_p = -2 ln(1 - p). Far in the upper tail p itself
  // carries a rounding of ~1e-16, which moves x by 1e-16 / density(x).
  for (double p : {1e-6, 0.005, 0.1, 0.5, 0.9, 0.995, 1 - 1e-9}) {
    const double x = -2 * std::log1p(-p);
    EXPECT_NEAR(ChiSquareQuantile(p, 2), x, 1e-11 * (1 + x) + 2e-16 / (0.5 * std::exp(-x / 2)))
        << p;
  }
  // dof 1: P(chi2_1 <= x) = erf(sqrt(x / 2)), and the quantile is z_{(1+p)/2}^2.
  for (double x : {1e-4, 0.3, 1.0, 3.84, 10.0, 30.0})
    EXPECT_NEAR(RegularizedGammaP(0.5, x / 2), std::erf(std::sqrt(x / 2)), 1e-14) << x;
  EXPECT_NEAR(ChiSquareQuantile(0.95, 1), 1.959963984540054 * 1.959963984540054, 1e-11);
  // Integer a: P(a, x) = 1 - e^{-x} sum_{k<a} x^k / k!.
  for (double x : {0.5, 3.0, 12.0, 40.0}) {
    double s = 0, term = 1;
    for (int k = 0; k < 7; ++k) {
      s += term;
      term *= x / (k + 1);
    }
    EXPECT_NEAR(RegularizedGammaP(7, x), 1 - std::exp(-x) * s, 1e-14) << x;
  }
  // Large dof: the quantile inverts the CDF, and is near Wilson–Hilferty.
  for (double dof : {50.0, 1e4, 1e6}) {
    for (double p : {0.005, 0.995}) {
      const double x = ChiSquareQuantile(p, dof);
      EXPECT_NEAR(RegularizedGammaP(dof / 2, x / 2), p, 1e-10) << dof;
      const double z = NormalQuantile(p), h = 2 / (9 * dof);
      EXPECT_NEAR(x / (dof * std::pow(1 - h + z * std::sqrt(h), 3)), 1.0, 2e-3) << dof;
    }
  }
  EXPECT_NEAR(NormalQuantile(0.975), 1.959963984540054, 1e-13);
  EXPECT_NEAR(NormalQuantile(0.5), 0.0, 1e-15);
  EXPECT_TRUE(std::isnan(ChiSquareQuantile(0.0, 3)));
  EXPECT_TRUE(std::isnan(ChiSquareQuantile(0.5, 0)));
}

TEST(MonteCarloSumsTest, ExactSumIsAssociative) {
  // Sums of the same terms in different orders and groupings have identical bits.
  std::vector<double> terms;
  for (int i = 0; i < 1000; ++i) terms.push_back(std::pow(-1.3, i % 37) * (1 + i) * 1e-3);
  ExactSum forward, backward, halves_a, halves_b;
  for (double t : terms) forward.Add(t);
  for (auto it = terms.rbegin(); it != terms.rend(); ++it) backward.Add(*it);
  for (size_t i = 0; i < terms.size(); ++i) (i < 300 ? halves_a : halves_b).Add(terms[i]);
  halves_b.Merge(halves_a);
  EXPECT_TRUE(forward == backward);
  EXPECT_TRUE(forward == halves_b);
  double plain = 0;
  for (double t : terms) plain += t;
  EXPECT_NEAR(forward.Value(), plain, 1e-12 * std::fabs(plain) + 1e-15);
  ExactSum negative;
  negative.Add(-2.5);
  negative.Add(1.0);
  EXPECT_EQ(negative.Value(), -1.5);
}

TEST(MonteCarloFactor, PsdSquareRoot) {
  Matrix A(3, 3);
  A << 4, 1, 0.5, 1, 3, 0.2, 0.5, 0.2, 2;
  Matrix S = PsdSquareRoot(A, "A");
  EXPECT_LT((S * S.transpose() - A).norm(), 1e-14 * A.norm());
  // Rank one (singular PSD): Cholesky fails, the eigen factor still reproduces it.
  Vector v(3);
  v << 1, -2, 0.5;
  const Matrix R1 = v * v.transpose();
  S = PsdSquareRoot(R1, "R1");
  EXPECT_LT((S * S.transpose() - R1).norm(), 1e-14 * R1.norm());
  EXPECT_EQ(PsdSquareRoot(Matrix::Zero(2, 2), "Z").norm(), 0.0);
  Matrix indefinite = Matrix::Identity(2, 2);
  indefinite(1, 1) = -1;
  EXPECT_THROW(PsdSquareRoot(indefinite, "Q"), std::invalid_argument);
  EXPECT_THROW(PsdSquareRoot(Matrix::Ones(2, 3), "Q"), std::invalid_argument);
}

TEST(MonteCarlo, StationaryGaussMarkovStaysInsideItsBounds) {
  const double sigma = 0.7, beta = 0.5;
  MonteCarloOptions o;
  o.dt = 0.1;
  o.duration = 20;
  o.runs = 4000;
  o.record_every = 10;
  o.seed = 2024;
  const MonteCarloSummary r =
      Simulate(GaussMarkov(sigma, beta), Matrix::Constant(1, 1, sigma * sigma), o);
  ASSERT_EQ(r.status, Status::kSuccess) << r.message;
  EXPECT_EQ(r.runs, 4000);
  ASSERT_EQ(r.records.size(), 21u);
  for (const MonteCarloRecord& rec : r.records) {
    // The propagated variance is the stationary one at every step.
    EXPECT_NEAR(rec.propagated_variance(0), sigma * sigma, 1e-12);
    EXPECT_EQ(rec.rank, 1);
  }
  // At 99 %, about 0.2 of 21 variances would fall outside: allow 2.
  EXPECT_EQ(r.variances_checked, 21);
  EXPECT_LE(r.variances_outside, 2);
  EXPECT_LE(r.means_outside, 2);
  EXPECT_LE(r.nees_outside, 2);
  // The chi-square band has the width a correct ensemble of 4000 needs: about +-4 %.
  const MonteCarloRecord& last = r.records.back();
  EXPECT_NEAR(last.variance_upper(0) / (sigma * sigma), 1 + 2.5758 * std::sqrt(2.0 / 4000), 3e-3);
}

TEST(MonteCarlo, ResonatorFromZeroMatchesPropagatedCovariance) {
  // P0 = 0: rank 0 at step 0 (no NEES there), then P grows towards the Example 4.9 steady state.
  MonteCarloOptions o;
  o.dt = 0.05;
  o.duration = 15;
  o.runs = 2000;
  o.record_every = 15;
  o.seed = 7;
  const MonteCarloSummary r = Simulate(Resonator(), Matrix::Zero(2, 2), o);
  ASSERT_EQ(r.status, Status::kSuccess) << r.message;
  EXPECT_EQ(r.records.front().rank, 0);
  EXPECT_EQ(r.records.front().ensemble_variance.norm(), 0.0);
  EXPECT_GT(r.records.back().rank, 0);
  // Closed form steady state (seed Example 4.9): P11 = q td / (4 a), P22 = q td / 4.
  const double a = 4 + 1 / 25.0;
  EXPECT_NEAR(r.records.back().propagated_variance(0), 0.3 * 5 / (4 * a), 2e-3);
  EXPECT_NEAR(r.records.back().propagated_variance(1), 0.3 * 5 / 4, 2e-2);
  // 2 states x 20 records at 99 %: about 0.4 expected outside each kind of check.
  EXPECT_GE(r.variances_checked, 38);
  EXPECT_LE(r.variances_outside, 3);
  EXPECT_LE(r.means_outside, 3);
  EXPECT_LE(r.nees_outside, 3);
  for (const MonteCarloRecord& rec : r.records)
    if (rec.rank == 2) EXPECT_NEAR(rec.nees / 2, 1.0, 0.15) << rec.step;
}

TEST(MonteCarlo, SingularQdUsesTheEigenFactor) {
  // Only state 0 is driven: Qd = diag(q', 0) is singular; state 1 decays from P0.
  Matrix F(2, 2);
  F << -1, 0, 0, -2;
  const LinearModel m = Model(F, Matrix::Identity(2, 1), Matrix::Constant(1, 1, 2.0));
  MonteCarloOptions o;
  o.dt = 0.1;
  o.duration = 2;
  o.runs = 3000;
  o.record_every = 4;
  o.seed = 99;
  const MonteCarloSummary r = Simulate(m, Matrix::Identity(2, 2), o);
  ASSERT_EQ(r.status, Status::kSuccess) << r.message;
  // Closed forms: P00 = 1 (stationary), P11(t) = e^{-4t}.
  for (const MonteCarloRecord& rec : r.records) {
    EXPECT_NEAR(rec.propagated_variance(0), 1.0, 1e-12);
    EXPECT_NEAR(rec.propagated_variance(1), std::exp(-4 * rec.time), 1e-12);
  }
  EXPECT_LE(r.variances_outside, 2);
  EXPECT_LE(r.nees_outside, 2);
}

TEST(MonteCarlo, BitwiseReproducibleWhateverTheThreadCount) {
  MonteCarloOptions o;
  o.dt = 0.05;
  o.duration = 2;
  o.runs = 257;
  o.record_every = 8;
  o.seed = 123456789;
  o.num_threads = 1;
  const MonteCarloSummary one = Simulate(Resonator(), Matrix::Identity(2, 2) * 0.1, o);
  for (int threads : {2, 3, 0}) {
    o.num_threads = threads;
    const MonteCarloSummary many = Simulate(Resonator(), Matrix::Identity(2, 2) * 0.1, o);
    ASSERT_EQ(many.records.size(), one.records.size());
    for (size_t k = 0; k < one.records.size(); ++k) {
      for (size_t i = 0; i < 2; ++i) {
        EXPECT_TRUE(many.sums.xx[k][i] == one.sums.xx[k][i]) << threads;
        EXPECT_TRUE(many.sums.x[k][i] == one.sums.x[k][i]) << threads;
      }
      EXPECT_TRUE(many.sums.nees[k] == one.sums.nees[k]);
      EXPECT_EQ(std::memcmp(many.records[k].ensemble_variance.data(),
                            one.records[k].ensemble_variance.data(), 2 * sizeof(double)),
                0);
    }
  }
  // Another seed gives another ensemble.
  o.seed = 123456790;
  const MonteCarloSummary other = Simulate(Resonator(), Matrix::Identity(2, 2) * 0.1, o);
  EXPECT_FALSE(other.sums.xx.back()[0] == one.sums.xx.back()[0]);
}

TEST(MonteCarlo, ShardsMergeExactly) {
  const LinearModel m = Resonator();
  const Matrix P0 = Matrix::Identity(2, 2) * 0.2;
  MonteCarloOptions o;
  o.dt = 0.1;
  o.duration = 3;
  o.record_every = 5;
  o.seed = 42;
  o.runs = 300;
  const MonteCarloSummary whole = Simulate(m, P0, o);
  o.runs = 100;
  o.first_run = 0;
  const MonteCarloSummary a = Simulate(m, P0, o);
  o.runs = 150;
  o.first_run = 100;
  const MonteCarloSummary b = Simulate(m, P0, o);
  o.runs = 50;
  o.first_run = 250;
  const MonteCarloSummary c = Simulate(m, P0, o);
  MonteCarloSums abc = a.sums, cba = c.sums;
  abc.Merge(b.sums);
  abc.Merge(c.sums);
  cba.Merge(b.sums);
  cba.Merge(a.sums);
  EXPECT_EQ(abc.runs, 300);
  const MonteCarloSummary merged = Summarize(m, P0, o, abc);
  const MonteCarloSummary merged2 = Summarize(m, P0, o, cba);
  ASSERT_EQ(merged.records.size(), whole.records.size());
  for (size_t k = 0; k < whole.records.size(); ++k) {
    for (Eigen::Index i = 0; i < 2; ++i) {
      EXPECT_EQ(merged.records[k].ensemble_variance(i), whole.records[k].ensemble_variance(i));
      EXPECT_EQ(merged2.records[k].ensemble_variance(i), whole.records[k].ensemble_variance(i));
      EXPECT_EQ(merged.records[k].ensemble_mean(i), whole.records[k].ensemble_mean(i));
    }
    EXPECT_EQ(merged.records[k].nees, whole.records[k].nees);
  }
  EXPECT_EQ(merged.variances_outside, whole.variances_outside);
  // Sums of another set-up do not merge.
  o.record_every = 3;
  o.runs = 10;
  const MonteCarloSummary other = Simulate(m, P0, o);
  EXPECT_THROW(abc.Merge(other.sums), std::invalid_argument);
}

TEST(MonteCarlo, SamplePathIsDeterministicAndHasTheRightVariance) {
  const LinearModel m = GaussMarkov(2.0, 1.0);
  const Matrix P0 = Matrix::Constant(1, 1, 4.0);
  const Matrix p1 = SamplePath(m, P0, 0.01, 1000, 5, 3);
  const Matrix p2 = SamplePath(m, P0, 0.01, 1000, 5, 3);
  const Matrix p3 = SamplePath(m, P0, 0.01, 1000, 5, 4);
  ASSERT_EQ(p1.cols(), 1001);
  EXPECT_EQ((p1 - p2).norm(), 0.0);
  EXPECT_GT((p1 - p3).norm(), 0.0);
  // Initial values over many runs have variance P0 = 4 (chi-square(2000)/2000 within +-9 %).
  double s = 0;
  for (int run = 0; run < 2000; ++run) {
    const double x0 = SamplePath(m, P0, 0.01, 0, 5, run)(0, 0);
    s += x0 * x0;
  }
  EXPECT_NEAR(s / 2000 / 4.0, 1.0, 0.09);
}

TEST(MonteCarlo, CancellationStopsTheEnsemble) {
  MonteCarloOptions o;
  o.dt = 0.01;
  o.duration = 10;
  o.runs = 1000;
  RequestCancellation();
  const MonteCarloSummary r = Simulate(GaussMarkov(1, 1), Matrix::Ones(1, 1), o);
  ResetCancellation();
  EXPECT_EQ(r.status, Status::kCancelled);
  EXPECT_LT(r.sums.runs, 1000);
  EXPECT_NE(r.message.find("cancelled"), std::string::npos);
}

TEST(MonteCarlo, UnstableModelOverflowsCleanly) {
  MonteCarloOptions o;
  o.dt = 1;
  o.duration = 500;
  o.runs = 4;
  const MonteCarloSummary r =
      Simulate(Model(Matrix::Constant(1, 1, 3.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1)),
               Matrix::Ones(1, 1), o);
  EXPECT_EQ(r.status, Status::kOverflow);
  EXPECT_FALSE(r.message.empty());
}

TEST(MonteCarlo, BadInputThrows) {
  const LinearModel m = GaussMarkov(1, 1);
  const Matrix P0 = Matrix::Ones(1, 1);
  MonteCarloOptions good;
  good.dt = 0.1;
  good.duration = 1;
  good.runs = 2;
  auto with = [&](auto change) {
    MonteCarloOptions o = good;
    change(o);
    return o;
  };
  EXPECT_NO_THROW(Simulate(m, P0, good));
  EXPECT_THROW(Simulate(m, P0, with([](auto& o) { o.dt = 0; })), std::invalid_argument);
  EXPECT_THROW(Simulate(m, P0, with([](auto& o) { o.dt = NAN; })), std::invalid_argument);
  EXPECT_THROW(Simulate(m, P0, with([](auto& o) { o.duration = -1; })), std::invalid_argument);
  EXPECT_THROW(Simulate(m, P0, with([](auto& o) { o.duration = INFINITY; })),
               std::invalid_argument);
  EXPECT_THROW(Simulate(m, P0, with([](auto& o) { o.runs = 0; })), std::invalid_argument);
  EXPECT_THROW(Simulate(m, P0, with([](auto& o) { o.first_run = -1; })), std::invalid_argument);
  EXPECT_THROW(Simulate(m, P0, with([](auto& o) { o.record_every = 0; })),
               std::invalid_argument);
  EXPECT_THROW(Simulate(m, P0, with([](auto& o) { o.confidence = 1; })), std::invalid_argument);
  EXPECT_THROW(Simulate(m, P0, with([](auto& o) { o.duration = 1e12; })),
               std::invalid_argument);
  EXPECT_THROW(Simulate(m, Matrix::Ones(2, 2), good), std::invalid_argument);
  EXPECT_THROW(Simulate(m, Matrix::Constant(1, 1, -1), good), std::invalid_argument);
  EXPECT_THROW(Simulate(m, Matrix::Constant(1, 1, NAN), good), std::invalid_argument);
  LinearModel broken = m;
  broken.Qc = Matrix::Ones(2, 2);
  EXPECT_THROW(Simulate(broken, P0, good), std::invalid_argument);
  MonteCarloSums empty;
  EXPECT_THROW(Summarize(m, P0, good, empty), std::invalid_argument);
}

// Each invalid field: IsValid false with a reason naming it, Simulate() throws InputError
// "MonteCarloOptions: <reason>". Summarize() ignores runs but checks the rest.
TEST(MonteCarlo, OptionsIsValid) {
  const LinearModel m = GaussMarkov(1, 1);
  const Matrix P0 = Matrix::Ones(1, 1);
  MonteCarloOptions good;
  good.dt = 0.1;
  good.duration = 1;
  good.runs = 2;
  std::string why = "unchanged";
  EXPECT_TRUE(good.IsValid(&why));
  EXPECT_EQ(why, "unchanged");
  EXPECT_FALSE(MonteCarloOptions{}.IsValid(nullptr));  // dt is required
  const auto expect_invalid = [&](auto change, const std::string& field) {
    MonteCarloOptions o = good;
    change(o);
    std::string reason;
    EXPECT_FALSE(o.IsValid(&reason)) << field;
    EXPECT_FALSE(o.IsValid(nullptr)) << field;
    EXPECT_NE(reason.find(field), std::string::npos) << reason;
    try {
      (void)Simulate(m, P0, o);
      ADD_FAILURE() << "no exception for " << field;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), "MonteCarloOptions: " + reason);
    }
  };
  expect_invalid([](auto& o) { o.dt = -1; }, "dt");
  expect_invalid([](auto& o) { o.duration = NAN; }, "duration");
  expect_invalid([](auto& o) { o.duration = 1e12; }, "duration / dt");
  expect_invalid([](auto& o) { o.runs = 0; }, "runs");
  expect_invalid([](auto& o) { o.runs = (1LL << 40) + 1; }, "runs");
  expect_invalid([](auto& o) { o.first_run = -1; }, "first_run");
  expect_invalid([](auto& o) { o.record_every = 0; }, "record_every");
  expect_invalid([](auto& o) { o.confidence = 0; }, "confidence");
  expect_invalid([](auto& o) { o.rank_tolerance = 1; }, "rank_tolerance");
  expect_invalid([](auto& o) { o.num_threads = -1; }, "num_threads");
  // Summarize() of real sums with runs = 0 in the options: runs is not its business.
  const MonteCarloSummary s = Simulate(m, P0, good);
  MonteCarloOptions no_runs = good;
  no_runs.runs = 0;
  EXPECT_EQ(Summarize(m, P0, no_runs, s.sums).runs, 2);
  no_runs.record_every = 0;
  EXPECT_THROW(Summarize(m, P0, no_runs, s.sums), InputError);
}

}  // namespace
}  // namespace covprop
