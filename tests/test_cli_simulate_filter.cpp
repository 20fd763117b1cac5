// Monte Carlo validation of the aided analysis (docs/analysis.md#monte-carlo-validation-of-the-
// filter): SimulateFilter's reference is the covariance AnalyzeCovariance propagates, the
// ensemble of Kalman-filter estimation errors stays inside its chi-square bounds and far below
// the unaided covariance, shards merge exactly, and `covprop simulate` on a model with
// measurements runs the filter (--no-updates: the unaided paths).

#include <gtest/gtest.h>

#include <string>

#include "cli_test_support.hpp"
#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/analysis/monte_carlo.hpp"
#include "covprop/models/model_file.hpp"
#include "walk_and_gm_model.hpp"

namespace covprop {
namespace {

using test::Contains;
using test::JsonNumber;
using test::RunResult;

std::string AidedYaml() {
  return std::string(test::kWalkAndGmModel) + R"(measurements:
  - name: sum
    states: {walk.x: 1.0, gm.y: 1.0}
    sigma: 0.7
    period: 1.0
    outages: [[4.0, 6.1]]
  - {name: y, states: {gm.y: 1.0}, sigma: 0.2, period: 2.0}
)";
}

MonteCarloOptions Options(long long runs, long long first_run = 0) {
  MonteCarloOptions o;
  o.dt = 0.5;
  o.duration = 10;
  o.runs = runs;
  o.first_run = first_run;
  o.seed = 7;
  o.num_threads = 2;
  return o;
}

TEST(SimulateFilter, EnsembleOfEstimationErrorsMatchesTheAidedAnalysis) {
  const LoadedModel m = LoadModelString(AidedYaml());
  const MonteCarloSummary r = SimulateFilter(m.model, m.P0, m.measurements, Options(4000));
  ASSERT_EQ(r.status, Status::kSuccess) << r.message;
  // The reference is the analysis covariance (after the updates of each recorded step).
  CovarianceAnalysisOptions a;
  a.record_interval = 0.5;
  a.error_budget = false;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, a);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  const Vector& last = r.records.back().propagated_variance;
  for (int i = 0; i < 2; ++i)
    EXPECT_NEAR(last(i), s.P(i, i), 1e-12 * s.P(i, i)) << i;
  // 21 records x 2 states at 99 %: about 0.4 expected outside.
  EXPECT_EQ(r.variances_checked, 42);
  EXPECT_LE(r.variances_outside, 3);
  EXPECT_LE(r.means_outside, 3);
  EXPECT_LE(r.nees_outside, 2);
  // The filter matters: the walk's error ends far below its unaided variance 4 + 0.3 t.
  const double ensemble = r.records.back().ensemble_variance(0);
  EXPECT_LT(ensemble, 0.25 * test::WalkVar(10.0));
  EXPECT_GT(ensemble, r.records.back().variance_lower(0));
  EXPECT_LT(ensemble, r.records.back().variance_upper(0));
}

TEST(SimulateFilter, ShardsMergeExactly) {
  const LoadedModel m = LoadModelString(AidedYaml());
  const MonteCarloSummary all = SimulateFilter(m.model, m.P0, m.measurements, Options(600));
  MonteCarloSummary a = SimulateFilter(m.model, m.P0, m.measurements, Options(250));
  const MonteCarloSummary b = SimulateFilter(m.model, m.P0, m.measurements, Options(350, 250));
  a.sums.Merge(b.sums);
  ASSERT_EQ(a.sums.runs, 600);
  for (size_t k = 0; k < all.sums.xx.size(); ++k) {
    EXPECT_EQ(a.sums.nees[k], all.sums.nees[k]);
    for (size_t i = 0; i < 2; ++i) EXPECT_EQ(a.sums.xx[k][i], all.sums.xx[k][i]);
  }
  const MonteCarloSummary merged =
      SummarizeFilter(m.model, m.P0, m.measurements, Options(1), a.sums);
  EXPECT_EQ(merged.records.back().ensemble_variance, all.records.back().ensemble_variance);
}

// Without measurements the filter run is the unaided one, bit for bit.
TEST(SimulateFilter, NoMeasurementsIsSimulate) {
  const LoadedModel m = LoadModelString(AidedYaml());
  const MonteCarloSummary f = SimulateFilter(m.model, m.P0, {}, Options(300));
  const MonteCarloSummary u = Simulate(m.model, m.P0, Options(300));
  for (size_t k = 0; k < u.sums.xx.size(); ++k)
    for (size_t i = 0; i < 2; ++i) EXPECT_EQ(f.sums.xx[k][i], u.sums.xx[k][i]);
}

class CliSimulateFilterTest : public test::CliFixture {};

TEST_F(CliSimulateFilterTest, SimulateRunsTheFilterOnAModelWithMeasurements) {
  const auto aided = WriteText("aided.yaml", AidedYaml());
  const RunResult r = Run({"simulate", aided, "--runs", "2000", "--duration", "10",
                           "--record-every", "1", "--seed", "1", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"filter\": true")) << r.out;
  // The records of one ensemble are correlated (the same paths 0.5 s apart), so excursions come
  // in clusters: a few seeds put 3 NEES values of 21 outside; seed 1 none.
  EXPECT_EQ(JsonNumber(r.out, "variances_checked"), 42);
  EXPECT_LE(JsonNumber(r.out, "variances_outside"), 3);
  EXPECT_LE(JsonNumber(r.out, "nees_outside"), 2);
  // A shard of the same ensemble, and the unaided paths with --no-updates.
  const RunResult shard = Run({"simulate", aided, "--runs", "500", "--first-run", "2000",
                               "--duration", "10", "--json"});
  ASSERT_EQ(shard.code, 0) << shard.err;
  const auto plain = WriteText("plain.yaml", test::kWalkAndGmModel);
  const RunResult u = Run({"simulate", aided, "--runs", "200", "--duration", "10", "--json",
                           "--no-updates"});
  const RunResult p = Run({"simulate", plain, "--runs", "200", "--duration", "10", "--json"});
  ASSERT_EQ(u.code, 0) << u.err;
  EXPECT_TRUE(Contains(u.out, "\"filter\": false")) << u.out;
  EXPECT_EQ(JsonNumber(u.out, "final_nees"), JsonNumber(p.out, "final_nees"));
}

}  // namespace
}  // namespace covprop
