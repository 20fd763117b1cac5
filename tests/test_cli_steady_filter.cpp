// `covprop steady MODEL.yaml` on a model with measurements (docs/analysis.md#steady-state-with-
// measurements): a scalar Gauss-Markov state measured every T against the scalar discrete
// Riccati equation solved by hand, the walk + Gauss-Markov model against the limit of the
// analysis recursion (AnalyzeCovariance run long), an unobserved random walk named as having no
// steady state, --no-updates as the unaided steady state, and the bad inputs (periods that
// differ).

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "cli_test_support.hpp"
#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/models/model_file.hpp"
#include "walk_and_gm_model.hpp"

namespace covprop {
namespace {

using test::Contains;
using test::JsonNumber;
using test::RunResult;

double Rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

// The number `key` of the JSON states entry of state `name`.
double StateNumber(const std::string& json, const std::string& name, const std::string& key) {
  const size_t at = json.find("{\"name\": \"" + name + "\"");
  if (at == std::string::npos) return std::nan("");
  return JsonNumber(json.substr(at), key);
}

class CliSteadyFilterTest : public test::CliFixture {};

// x' = -x / tau + w (tau = 2, Qc = q = 0.8), z = x + v every T = 1 s, r = 0.25. Over one period
// phi = e^{-T/tau}, qd = (q tau / 2)(1 - phi^2), and the steady predicted P solves
//   P = phi^2 P r / (P + r) + qd  <=>  P^2 + (r (1 - phi^2) - qd) P - qd r = 0,
// its positive root; the updated one is P r / (P + r).
TEST_F(CliSteadyFilterTest, GaussMarkovMatchesTheScalarRiccatiEquation) {
  const auto model = WriteText("gm.yaml", R"(name: gm
dt: 0.1
blocks:
  - name: gm
    type: custom
    states: [y]
    units: [m]
    F: [[-0.5]]
    G: [[1.0]]
    Qc: [[0.8]]
    initial_sigma: [1.0]
measurements:
  - {name: z, states: {gm.y: 1.0}, sigma: 0.5, period: 1.0}
)");
  const RunResult r = Run({"steady", model, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const double phi = std::exp(-0.5), r0 = 0.25, qd = 0.8 * (1 - phi * phi);
  const double b = r0 * (1 - phi * phi) - qd;
  const double prior = 0.5 * (-b + std::sqrt(b * b + 4 * qd * r0));
  const double posterior = prior * r0 / (prior + r0);
  EXPECT_LE(Rel(std::pow(StateNumber(r.out, "gm.y", "sigma_predicted"), 2), prior), 1e-10)
      << r.out;
  EXPECT_LE(Rel(std::pow(StateNumber(r.out, "gm.y", "sigma_updated"), 2), posterior), 1e-10);
  EXPECT_EQ(JsonNumber(r.out, "period"), 1.0);
  EXPECT_TRUE(Contains(r.out, "\"kind\": \"filter\"")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"complete\": true")) << r.out;
  // Text: both sigmas per state.
  const RunResult t = Run({"steady", model});
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_TRUE(Contains(t.out, "sigma predicted")) << t.out;
  // --no-updates: the unaided steady state q tau / 2.
  const RunResult u = Run({"steady", model, "--json", "--no-updates"});
  ASSERT_EQ(u.code, 0) << u.err;
  EXPECT_LE(Rel(std::pow(StateNumber(u.out, "gm.y", "sigma"), 2), 0.8), 1e-12) << u.out;
}

// The analysis recursion (steps of dt = 0.5, an update every 1.5 s) run for 3000 s has
// converged: its last predicted and updated records equal the steady state.
TEST_F(CliSteadyFilterTest, EqualsTheLimitOfTheAnalysisRecursion) {
  const std::string yaml = std::string(test::kWalkAndGmModel) + R"(measurements:
  - name: sum
    states: {walk.x: 1.0, gm.y: 1.0}
    sigma: 0.7
    period: 1.5
  - name: rate
    states: {gm.y: 2.0}
    sigma: 1.5
    period: 1.5
)";
  const auto model = WriteText("wg.yaml", yaml);
  const RunResult r = Run({"steady", model, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  CovarianceAnalysisOptions o;
  o.duration = 3000;
  o.record_interval = 1.5;
  o.error_budget = false;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(LoadModelString(yaml), o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ASSERT_GE(s.records.size(), 2u);
  const CovarianceRecord& predicted = s.records[s.records.size() - 2];
  const CovarianceRecord& updated = s.records.back();
  ASSERT_EQ(predicted.kind, CovarianceRecordKind::kPredicted);
  ASSERT_EQ(updated.kind, CovarianceRecordKind::kUpdated);
  const std::vector<std::string> names{"walk.x", "gm.y"};
  for (int i = 0; i < 2; ++i) {
    EXPECT_LE(Rel(StateNumber(r.out, names[i], "sigma_predicted"), predicted.sigma(i)), 1e-10)
        << names[i] << "\n" << r.out;
    EXPECT_LE(Rel(StateNumber(r.out, names[i], "sigma_updated"), updated.sigma(i)), 1e-10)
        << names[i];
  }
  // The fixes bound the walk: far below its unaided growth over the same span.
  EXPECT_LT(updated.sigma(0), 1.0);
}

// A random walk nobody measures has no steady state: named, exit 3, the rest still printed.
TEST_F(CliSteadyFilterTest, UnobservedWalkIsNamed) {
  const auto model = WriteText("two.yaml", R"(name: two
dt: 0.5
blocks:
  - name: a
    type: custom
    states: [x, y]
    F: [[0.0, 0.0], [0.0, -0.5]]
    G: [[1.0, 0.0], [0.0, 1.0]]
    Qc: [[0.3, 0.0], [0.0, 0.8]]
    initial_sigma: [1.0, 1.0]
measurements:
  - {name: z, states: {a.y: 1.0}, sigma: 0.5, period: 1.0, outages: [[3, 4]]}
)");
  const RunResult r = Run({"steady", model, "--json"});
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"unsteady_states\": [\"a.x\"]")) << r.out;
  test::ExpectOneErrorLine(r);  // the warnings go to the JSON
  EXPECT_TRUE(Contains(r.out, "outages are ignored")) << r.out;
  EXPECT_GT(StateNumber(r.out, "a.y", "sigma_updated"), 0.0) << r.out;
}

TEST_F(CliSteadyFilterTest, DifferentPeriodsAreBadInput) {
  const std::string yaml = std::string(test::kWalkAndGmModel) + R"(measurements:
  - {name: a, states: {walk.x: 1.0}, sigma: 0.7, period: 1.0}
  - {name: b, states: {gm.y: 1.0}, sigma: 0.7, period: 2.0}
)";
  const RunResult r = Run({"steady", WriteText("bad.yaml", yaml)});
  EXPECT_EQ(r.code, 2) << r.err;
  test::ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, "one common period")) << r.err;
}

}  // namespace
}  // namespace covprop
