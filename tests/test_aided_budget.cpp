// The error budget of an aided analysis (docs/analysis.md#error-budget-with-updates): the
// closed forms of a random constant measured by two sensors, the walk + Gauss-Markov model's
// parts against a dense recursion of each part through the same gains written here, a full R
// against its whitened sequential form, consider states and the ins69_gnss model summing to
// the total.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <string>
#include <vector>

#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/models/model_file.hpp"
#include "walk_and_gm_model.hpp"
#include "aided_test_models.hpp"

namespace covprop {
namespace {

double Rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

// Column of source `name` in the budget, -1 when absent.
Eigen::Index SourceColumn(const CovarianceAnalysisSummary& s, const std::string& name) {
  for (size_t j = 0; j < s.budget_sources.size(); ++j)
    if (s.budget_sources[j].name == name) return static_cast<Eigen::Index>(j);
  return -1;
}

// Largest relative difference between the sum of the parts and P's diagonal at the end.
double SumError(const CovarianceAnalysisSummary& s) {
  const Matrix& v = s.budget_records.back().variances;
  double worst = 0;
  for (Eigen::Index i = 0; i < s.P.rows(); ++i)
    if (s.P(i, i) > 0) worst = std::max(worst, Rel(v.row(i).sum(), s.P(i, i)));
  return worst;
}

// x a random constant (sigma0 = 2) measured by z1 (sigma 0.5, every 1 s) and z2 (sigma 1, every
// 2 s). The estimate after k1, k2 updates is the information-weighted mean, so its error is
//   e = (e0 / s0 + sum v1 / r1 + sum v2 / r2) / I,   I = 1 / s0 + k1 / r1 + k2 / r2,
// and the variance splits as (1/s0) / I^2 (P0) + (k1/r1) / I^2 (z1) + (k2/r2) / I^2 (z2); for one
// sensor the P0 part is s0 r^2 / (r + k s0)^2 and the noise part k s0^2 r / (r + k s0)^2.
TEST(AidedBudget, RandomConstantPartsFollowTheClosedForms) {
  const LoadedModel m = LoadModelString(covprop_test::RandomConstantModelHead() + R"(  - {name: z1, states: {c.x: 1.0}, sigma: 0.5, period: 1.0}
  - {name: z2, states: {c.x: 1.0}, sigma: 1.0, period: 2.0}
)");
  CovarianceAnalysisOptions o;
  o.record_interval = 0.5;
  o.budget_every_records = 1;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ASSERT_EQ(s.budget_sources.size(), 3u);
  EXPECT_EQ(s.budget_sources[0].name, "P0:c");
  EXPECT_EQ(s.budget_sources[1].name, "meas:z1");
  EXPECT_EQ(s.budget_sources[2].name, "meas:z2");
  EXPECT_EQ(s.budget_sources[1].kind, BudgetSource::Kind::kMeasurement);
  ASSERT_EQ(s.budget_records.size(), 21u);  // t = 0, 0.5, ..., 10
  const double s0 = 4.0, r1 = 0.25, r2 = 1.0;
  for (const ErrorBudgetRecord& b : s.budget_records) {
    const double k1 = std::floor(b.time), k2 = std::floor(b.time / 2);
    const double info = 1 / s0 + k1 / r1 + k2 / r2;
    EXPECT_LE(Rel(b.variances(0, 0), (1 / s0) / (info * info)), 1e-12) << b.time;
    if (k1 == 0) {
      EXPECT_EQ(b.variances(0, 1), 0.0);
    } else {
      EXPECT_LE(Rel(b.variances(0, 1), (k1 / r1) / (info * info)), 1e-12) << b.time;
    }
    if (k2 == 0) {
      EXPECT_EQ(b.variances(0, 2), 0.0);
    } else {
      EXPECT_LE(Rel(b.variances(0, 2), (k2 / r2) / (info * info)), 1e-12) << b.time;
    }
    if (k2 == 0 && k1 > 0)  // one sensor so far: the textbook forms
      EXPECT_LE(Rel(b.variances(0, 0), s0 * r1 * r1 / std::pow(r1 + k1 * s0, 2)), 1e-12);
  }
  EXPECT_LE(s.budget_check, 1e-12);
  EXPECT_LE(SumError(s), 1e-12);
}

// Each part through the gains of the total, by a dense recursion: Phi, Qd exact, the gain from
// the total P, the Joseph form (I - K H) P_j (I - K H)^T (+ K R K^T for the measurement part).
TEST(AidedBudget, WalkAndGaussMarkovPartsMatchADenseRecursion) {
  const std::string yaml = std::string(test::kWalkAndGmModel) + R"(measurements:
  - name: sum
    states: {walk.x: 1.0, gm.y: 1.0}
    sigma: 0.7
    period: 1.5
    outages: [[4.0, 6.1]]
)";
  CovarianceAnalysisOptions o;
  o.record_interval = 0.5;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(LoadModelString(yaml), o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  const std::vector<std::string> names{"P0:walk", "P0:gm", "noise:walk", "noise:gm", "meas:sum"};
  ASSERT_EQ(s.budget_sources.size(), names.size());
  for (size_t j = 0; j < names.size(); ++j) EXPECT_EQ(s.budget_sources[j].name, names[j]);

  const double dt = 0.5;
  Eigen::Matrix2d Phi = Eigen::Matrix2d::Zero();
  Phi(0, 0) = 1.0;
  Phi(1, 1) = std::exp(-0.5 * dt);
  std::vector<Eigen::Matrix2d> part(5, Eigen::Matrix2d::Zero()), qd(5, Eigen::Matrix2d::Zero());
  part[0](0, 0) = 4.0;
  part[1](1, 1) = 0.01;
  qd[2](0, 0) = 0.3 * dt;
  qd[3](1, 1) = 0.8 * (1 - std::exp(-dt));
  Eigen::Matrix2d P = part[0] + part[1];
  const Eigen::RowVector2d H(1.0, 1.0);
  const double R = 0.49;
  for (int k = 1; k <= 20; ++k) {
    P = Phi * P * Phi.transpose() + qd[2] + qd[3];
    for (int j = 0; j < 5; ++j) part[j] = Phi * part[j] * Phi.transpose() + qd[j];
    const double t = k * dt;
    if (k % 3 == 0 && !(t >= 4.0 && t <= 6.1)) {
      const Eigen::Vector2d K = P * H.transpose() / ((H * P * H.transpose())(0, 0) + R);
      const Eigen::Matrix2d A = Eigen::Matrix2d::Identity() - K * H;
      P = A * P * A.transpose() + K * R * K.transpose();
      for (int j = 0; j < 5; ++j) part[j] = A * part[j] * A.transpose();
      part[4] += K * R * K.transpose();
    }
  }
  const Matrix& v = s.budget_records.back().variances;
  EXPECT_EQ(s.budget_records.back().time, 10.0);
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 2; ++i)
      if (part[j](i, i) != 0.0) {
        EXPECT_LE(Rel(v(i, j), part[j](i, i)), 1e-11) << names[j] << " state " << i;
      } else {
        EXPECT_LE(std::abs(v(i, j)), 1e-15) << names[j] << " state " << i;
      }
  EXPECT_GT(v(0, 4), 0.0);  // the fixes' noise is a real share
  EXPECT_LE(s.budget_check, 1e-10);
  EXPECT_LE(SumError(s), 1e-12);
}

// A full R (one vector Joseph update) and its whitened form L^{-1} z (sequential scalars) have
// the same gains on the same states, so the same budget.
TEST(AidedBudget, FullRAgreesWithItsWhitenedSequentialForm) {
  const std::string full = covprop_test::ThreeStateModelWithFullR();
  const std::string white = covprop_test::ThreeStateModelWhitened();
  CovarianceAnalysisOptions o;
  const CovarianceAnalysisSummary a = AnalyzeCovariance(LoadModelString(full), o);
  const CovarianceAnalysisSummary b = AnalyzeCovariance(LoadModelString(white), o);
  ASSERT_EQ(a.status, Status::kSuccess) << a.message;
  ASSERT_EQ(b.status, Status::kSuccess) << b.message;
  ASSERT_EQ(a.budget_sources.size(), b.budget_sources.size());
  ASSERT_EQ(a.budget_records.size(), b.budget_records.size());
  const Matrix& va = a.budget_records.back().variances;
  const Matrix& vb = b.budget_records.back().variances;
  EXPECT_LE((va - vb).norm() / vb.norm(), 1e-12);
  EXPECT_GT(va(0, SourceColumn(a, "meas:z")), 0.0);
  EXPECT_LE(a.budget_check, 1e-10);
  EXPECT_LE(SumError(a), 1e-12);
}

// Schmidt-Kalman gains (zero rows for the consider states) keep the parts summing to the
// total; a considered random constant keeps its P0 share and gets none of the fixes' noise.
TEST(AidedBudget, ConsiderStatesSumToTheTotal) {
  const LoadedModel m = LoadModelString(R"(name: biased
dt: 0.5
duration: 20
blocks:
  - name: walk
    type: custom
    states: [x]
    F: [[0.0]]
    G: [[1.0]]
    Qc: [[0.3]]
    noises: [w]
    initial_sigma: [2.0]
  - name: bias
    type: custom
    states: [b]
    F: [[0.0]]
    initial_sigma: [0.4]
measurements:
  - {name: z, states: {walk.x: 1.0, bias.b: 1.0}, sigma: 0.5, period: 1.0}
  - {name: pair, rows: [{states: {walk.x: 1}}, {states: {bias.b: 1}}],
     R: [[1.0, 0.3], [0.3, 2.0]], period: 2.0}
)");
  CovarianceAnalysisOptions o;
  o.consider_states = {"bias"};
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  const Matrix& v = s.budget_records.back().variances;
  EXPECT_LE(Rel(v(1, SourceColumn(s, "P0:bias")), 0.16), 1e-14);  // a considered constant
  EXPECT_EQ(v(1, SourceColumn(s, "meas:z")), 0.0);
  EXPECT_EQ(v(1, SourceColumn(s, "meas:pair")), 0.0);
  EXPECT_GT(v(0, SourceColumn(s, "P0:bias")), 0.0);  // the bias leaks into the walk's estimate
  EXPECT_LE(s.budget_check, 1e-10);
  EXPECT_LE(SumError(s), 1e-12);
}

TEST(AidedBudget, Ins69GnssSumsToTheTotal) {
  const LoadedModel m =
      LoadModelFile(std::string(COVPROP_SOURCE_DIR) + "/examples/models/ins69_gnss.yaml");
  CovarianceAnalysisOptions o;
  o.duration = 300;
  o.record_interval = 1;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ASSERT_GE(SourceColumn(s, "meas:gnss"), 0);
  EXPECT_LE(s.budget_check, 1e-10);
  EXPECT_LE(SumError(s), 1e-10);
  // After 300 fixes the fixes' noise is a leading share of the horizontal position variance.
  const Matrix& v = s.budget_records.back().variances;
  EXPECT_GT(v(0, SourceColumn(s, "meas:gnss")), 0.1 * s.P(0, 0));
}

}  // namespace
}  // namespace covprop
