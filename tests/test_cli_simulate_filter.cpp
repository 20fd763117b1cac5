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
#include "covprop/core/error.hpp"
#include "covprop/models/measurements.hpp"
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

// The analysis the ensembles are checked against: records every 0.5 s (Options' dt), no budget.
CovarianceAnalysisSummary ReferenceAnalysis(const LoadedModel& m) {
  CovarianceAnalysisOptions a;
  a.record_interval = 0.5;
  a.error_budget = false;
  return AnalyzeCovariance(m, a);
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
  const CovarianceAnalysisSummary s = ReferenceAnalysis(m);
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

// The global check (family-wise NEES bounds) passes for the model as analysed and fails when
// the simulation's measurement noise is R * 2 or R / 2 (the filter's gains and the reference
// keep R): a real mismatch is found with few runs.
TEST(SimulateFilter, GlobalCheckPassesForTheModelAndFailsForAMismatch) {
  const LoadedModel m = LoadModelString(AidedYaml());
  MonteCarloOptions o = Options(400);
  const MonteCarloSummary good = SimulateFilter(m.model, m.P0, m.measurements, o);
  ASSERT_EQ(good.status, Status::kSuccess) << good.message;
  EXPECT_TRUE(good.consistent);
  EXPECT_EQ(good.nees_family_outside, 0);
  EXPECT_EQ(good.nees_checked, 21);
  EXPECT_DOUBLE_EQ(good.nees_fraction_outside, static_cast<double>(good.nees_outside) / 21.0);
  for (const MonteCarloRecord& rec : good.records) {  // the family bounds are the wider ones
    EXPECT_LT(rec.nees_family_lower, rec.nees_lower);
    EXPECT_GT(rec.nees_family_upper, rec.nees_upper);
  }
  o.measurement_noise_scale = 2.0;
  const MonteCarloSummary noisy = SimulateFilter(m.model, m.P0, m.measurements, o);
  ASSERT_EQ(noisy.status, Status::kSuccess) << noisy.message;
  EXPECT_FALSE(noisy.consistent);
  EXPECT_GE(noisy.nees_family_outside, 10);  // every record after the first updates
  EXPECT_GT(noisy.records.back().nees, noisy.records.back().nees_family_upper);
  // Two-sided: noise R / 2 in the simulation makes the errors smaller than the reference says.
  o.measurement_noise_scale = 0.5;
  const MonteCarloSummary quiet = SimulateFilter(m.model, m.P0, m.measurements, o);
  ASSERT_EQ(quiet.status, Status::kSuccess) << quiet.message;
  EXPECT_FALSE(quiet.consistent);
  EXPECT_LT(quiet.records.back().nees, quiet.records.back().nees_family_lower);
  // The truth paths are the same draws: at t = 0 (before any update) the NEES is unchanged.
  EXPECT_EQ(noisy.records.front().nees, good.records.front().nees);
  MonteCarloOptions bad = Options(10);
  bad.measurement_noise_scale = 0.0;
  EXPECT_THROW(SimulateFilter(m.model, m.P0, m.measurements, bad), InputError);
}

// The reference of the bundled 69-state GNSS model is the analysis covariance at every record
// (the same Phi, Q_d, P0, R, fix epochs and outage): the updated record of each time, every 19 s
// through the outage, to 1e-9.
TEST(SimulateFilter, Ins69GnssReferenceIsTheAnalysisCovariance) {
  const LoadedModel m = LoadModelFile(std::string(COVPROP_SOURCE_DIR) +
                                      "/examples/models/ins69_gnss.yaml");
  MonteCarloOptions o;
  o.dt = 1.0;
  o.duration = 1900;
  o.runs = 1;
  o.record_every = 19;
  o.num_threads = 1;
  const MonteCarloSummary r = SimulateFilter(m.model, m.P0, m.measurements, o);
  ASSERT_EQ(r.status, Status::kSuccess) << r.message;
  CovarianceAnalysisOptions a;
  a.duration = 1900;
  a.dt = 1.0;
  a.record_interval = 19;
  a.error_budget = false;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, a);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  size_t k = 0;
  int compared = 0;
  for (const MonteCarloRecord& rec : r.records) {
    while (k + 1 < s.records.size() && s.records[k + 1].time <= rec.time) ++k;  // the last one
    ASSERT_EQ(s.records[k].time, rec.time);
    for (Eigen::Index i = 0; i < m.model.num_states(); ++i) {
      const double want = s.records[k].sigma(i) * s.records[k].sigma(i);
      EXPECT_NEAR(rec.propagated_variance(i), want, 1e-9 * want) << rec.time << " " << i;
    }
    ++compared;
  }
  EXPECT_EQ(compared, 101);
}

// Explicit times: the simulation's epochs are the analysis's (reference equal to its P).
TEST(SimulateFilter, ExplicitTimesReferenceIsTheAnalysis) {
  const LoadedModel m = LoadModelString(std::string(test::kWalkAndGmModel) + R"(measurements:
  - {name: sum, states: {walk.x: 1.0, gm.y: 1.0}, sigma: 0.7, times: [0, 1.5, 2, 7.5]}
  - {name: y, states: {gm.y: 1.0}, sigma: 0.2, period: 2.0, times: [2, 3]}
)");
  const MonteCarloSummary r = SimulateFilter(m.model, m.P0, m.measurements, Options(50));
  ASSERT_EQ(r.status, Status::kSuccess) << r.message;
  const CovarianceAnalysisSummary s = ReferenceAnalysis(m);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.updates[0].updates, 4);
  EXPECT_EQ(s.updates[1].updates, 6);  // 2, 3, 4, 6, 8, 10
  size_t k = 0;
  for (const MonteCarloRecord& rec : r.records) {
    while (k + 1 < s.records.size() && s.records[k + 1].time <= rec.time) ++k;
    for (int i = 0; i < 2; ++i) {
      const double want = s.records[k].sigma(i) * s.records[k].sigma(i);
      EXPECT_NEAR(rec.propagated_variance(i), want, 1e-12 * want) << rec.time;
    }
  }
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
  // The global check and the per-record NEES.
  EXPECT_TRUE(Contains(r.out, "\"consistent\": true")) << r.out;
  EXPECT_EQ(JsonNumber(r.out, "nees_family_outside"), 0);
  EXPECT_EQ(JsonNumber(r.out, "nees_fraction_outside"), JsonNumber(r.out, "nees_outside") / 21);
  EXPECT_TRUE(Contains(r.out, "\"nees_records\": [{\"time\": 0, \"rank\": 2, \"nees\": "))
      << r.out;
  const RunResult text = Run({"simulate", aided, "--runs", "300", "--duration", "10"});
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_TRUE(Contains(text.out, "): consistent (0 outside)")) << text.out;
  const RunResult noisy = Run({"simulate", aided, "--runs", "300", "--duration", "10",
                               "--measurement-noise-scale", "2"});
  ASSERT_EQ(noisy.code, 0) << noisy.err;
  EXPECT_TRUE(Contains(noisy.out, "): NOT consistent (")) << noisy.out;
  const RunResult bad = Run({"simulate", aided, "--runs", "3", "--duration", "10",
                             "--measurement-noise-scale", "0"});
  EXPECT_EQ(bad.code, 2) << bad.err;
  test::ExpectOneErrorLine(bad);
  EXPECT_TRUE(Contains(bad.err, "--measurement-noise-scale")) << bad.err;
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
