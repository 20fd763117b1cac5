// Design versus truth (docs/analysis.md#design-versus-truth): a design equal to the truth gives
// the ordinary analysis; a design that omits a Gauss-Markov bias believes a smaller sigma than
// it gets, checked against a dense recursion over [x; x_hat] (not the library's [x; e]) written
// here; bad designs are input errors.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <string>

#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/core/error.hpp"
#include "covprop/models/model_file.hpp"
#include "walk_and_gm_model.hpp"

namespace covprop {
namespace {

double Rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

TEST(DesignAnalysis, DesignEqualToTheTruthIsTheOrdinaryAnalysis) {
  const LoadedModel m = LoadModelString(std::string(test::kWalkAndGmModel) + R"(measurements:
  - name: sum
    states: {walk.x: 1.0, gm.y: 1.0}
    sigma: 0.7
    period: 1.5
    outages: [[4.0, 6.1]]
  - {name: pair, rows: [{states: {walk.x: 1}}, {states: {gm.y: 1}}],
     R: [[1.0, 0.3], [0.3, 2.0]], period: 2.0}
)");
  CovarianceAnalysisOptions o;
  o.record_interval = 0.5;
  const CovarianceAnalysisSummary a = AnalyzeCovariance(m, o);
  o.design = m;
  const CovarianceAnalysisSummary d = AnalyzeCovariance(m, o);
  ASSERT_EQ(a.status, Status::kSuccess) << a.message;
  ASSERT_EQ(d.status, Status::kSuccess) << d.message;
  EXPECT_EQ(d.truth_states, (std::vector<Eigen::Index>{0, 1}));
  ASSERT_EQ(d.records.size(), a.records.size());
  ASSERT_EQ(d.believed_records.size(), a.records.size());
  for (size_t k = 0; k < a.records.size(); ++k) {
    EXPECT_EQ(d.records[k].time, a.records[k].time);
    EXPECT_EQ(d.records[k].kind, a.records[k].kind);
    EXPECT_EQ(d.believed_records[k].kind, a.records[k].kind);
    for (int i = 0; i < 2; ++i) {
      EXPECT_LE(Rel(d.records[k].sigma(i), a.records[k].sigma(i)), 1e-12) << k;
      EXPECT_LE(Rel(d.believed_records[k].sigma(i), a.records[k].sigma(i)), 1e-12) << k;
    }
  }
  EXPECT_LE((d.P - a.P).norm() / a.P.norm(), 1e-12);
  EXPECT_EQ(d.updates[0].updates, a.updates[0].updates);
  EXPECT_EQ(d.updates[0].skipped, 2);
}

// Truth: x a random walk (q = 0.3, sigma0 = 2) and b a Gauss-Markov bias (tau = 20, q = 0.02,
// sigma0 = 0.5), z = x + b every 1 s (sigma 0.3). Design: x alone, z = x with the same sigma.
TEST(DesignAnalysis, OmittedBiasAgainstADenseRecursion) {
  const char* truth_yaml = R"(name: truth
dt: 0.5
duration: 40
blocks:
  - name: walk
    type: custom
    states: [x]
    F: [[0.0]]
    G: [[1.0]]
    Qc: [[0.3]]
    initial_sigma: [2.0]
  - name: bias
    type: custom
    states: [b]
    F: [[-0.05]]
    G: [[1.0]]
    Qc: [[0.02]]
    initial_sigma: [0.5]
measurements:
  - {name: z, states: {walk.x: 1.0, bias.b: 1.0}, sigma: 0.3, period: 1.0}
)";
  const char* design_yaml = R"(name: design
blocks:
  - name: walk
    type: custom
    states: [x]
    F: [[0.0]]
    G: [[1.0]]
    Qc: [[0.3]]
    initial_sigma: [2.0]
measurements:
  - {name: z, states: {walk.x: 1.0}, sigma: 0.3, period: 1.0}
)";
  CovarianceAnalysisOptions o;
  o.design = LoadModelString(design_yaml);
  o.record_interval = 1.0;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(LoadModelString(truth_yaml), o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ASSERT_EQ(s.state_names, std::vector<std::string>{"walk.x"});
  EXPECT_EQ(s.truth_states, std::vector<Eigen::Index>{0});

  // z = [x; b; x_hat]: x_hat- = x_hat, x_hat+ = (1 - k) x_hat + k (x + b + v); e = x_hat - x.
  const double dt = 0.5, q = 0.3, r = 0.09, tau = 20, qb = 0.02;
  const double fb = std::exp(-dt / tau);
  Eigen::Matrix3d Phi = Eigen::Matrix3d::Identity(), Q = Eigen::Matrix3d::Zero();
  Phi(1, 1) = fb;
  Q(0, 0) = q * dt;
  Q(1, 1) = 0.5 * qb * tau * (1 - fb * fb);
  Eigen::Matrix3d C = Eigen::Vector3d(4.0, 0.25, 0.0).asDiagonal();  // x_hat(0) = 0
  double p = 4.0;                                                    // the design's variance
  const Eigen::RowVector3d err(-1.0, 0.0, 1.0);                      // e = x_hat - x
  size_t rec = 1;
  for (int k = 1; k <= 80; ++k) {
    C = Phi * C * Phi.transpose() + Q;
    p += q * dt;
    if (k % 2 != 0) continue;
    const double t = k * dt;
    ASSERT_LT(rec + 1, s.records.size());
    EXPECT_EQ(s.records[rec].time, t);
    EXPECT_LE(Rel(s.records[rec].sigma(0), std::sqrt(err * C * err.transpose())), 1e-12) << t;
    EXPECT_LE(Rel(s.believed_records[rec].sigma(0), std::sqrt(p)), 1e-12) << t;
    const double g = p / (p + r);
    Eigen::Matrix3d U = Eigen::Matrix3d::Identity();
    U.row(2) << g, g, 1 - g;
    C = U * C * U.transpose();
    C(2, 2) += g * r * g;
    p = (1 - g) * p * (1 - g) + g * r * g;
    EXPECT_LE(Rel(s.records[rec + 1].sigma(0), std::sqrt(err * C * err.transpose())), 1e-12) << t;
    EXPECT_LE(Rel(s.believed_records[rec + 1].sigma(0), std::sqrt(p)), 1e-12) << t;
    rec += 2;
  }
  EXPECT_EQ(rec, s.records.size());
  // The omitted bias: the filter believes less than it gets.
  EXPECT_GT(s.records.back().sigma(0), 1.2 * s.believed_records.back().sigma(0));
  EXPECT_LE(Rel(s.P(0, 0), err * C * err.transpose()), 1e-12);
  EXPECT_LE(Rel(s.believed_P(0, 0), p), 1e-12);
}

TEST(DesignAnalysis, BadDesignsAreInputErrors) {
  const LoadedModel truth = LoadModelString(std::string(test::kWalkAndGmModel) + R"(measurements:
  - {name: z, states: {walk.x: 1.0}, sigma: 0.7, period: 1.0}
)");
  CovarianceAnalysisOptions o;
  auto message = [&](const std::string& design) {
    o.design = LoadModelString(design);
    try {
      AnalyzeCovariance(truth, o);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string base = R"(name: d
blocks:
  - {name: walk, type: custom, states: [x], F: [[0.0]], G: [[1.0]], Qc: [[0.3]],
     initial_sigma: [2.0]}
)";
  EXPECT_NE(message(R"(name: d
blocks:
  - {name: other, type: custom, states: [x], F: [[0.0]], initial_sigma: [1.0]}
)").find("design: state 'other.x' is not a state of the truth model"),
            std::string::npos);
  const std::string meas = "measurements:\n  - {states: {walk.x: 1.0}, sigma: 1, period: 1, ";
  EXPECT_NE(message(base + meas + "name: w}\n")
                .find("design: measurement 'w' is not a measurement of the truth model"),
            std::string::npos);
  EXPECT_EQ(message(base + meas + "name: z}\n"), "no error");
}

}  // namespace
}  // namespace covprop
