// AnalyzeCovariance with measurement updates (docs/analysis.md#measurement-updates): the closed
// form of a random constant measured every T, a walk + Gauss-Markov model against a dense
// Kalman recursion written here, an outage against the unaided closed form, the sequential
// scalar updates against the full-R Joseph update, symmetry and PSD on the bundled
// ins69_gnss model, apply_updates = false bitwise the unaided run, consider states
// (Schmidt-Kalman) against a dense recursion, epochs off the grid.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <string>
#include <vector>

#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/analysis/filter_steady_state.hpp"
#include "covprop/core/error.hpp"
#include "covprop/models/model_file.hpp"
#include "walk_and_gm_model.hpp"
#include "aided_test_models.hpp"

namespace covprop {
namespace {

using Kind = CovarianceRecordKind;

double Rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

// x a random constant (sigma0 = 2) measured directly with sigma 0.5 every `period`.
std::string RandomConstant(const std::string& schedule) {
  return covprop_test::RandomConstantModelHead() + R"(  - name: z
    states: {c.x: 1.0}
    sigma: 0.5
)" + schedule;
}

TEST(AidedAnalysis, RandomConstantFollowsTheClosedForm) {
  const LoadedModel m = LoadModelString(RandomConstant("    period: 1.0\n"));
  CovarianceAnalysisOptions o;
  o.record_interval = 0.5;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ASSERT_EQ(s.updates.size(), 1u);
  EXPECT_EQ(s.updates[0].name, "z");
  EXPECT_EQ(s.updates[0].updates, 10);  // t = 1, 2, ..., 10
  EXPECT_EQ(s.updates[0].skipped, 0);
  const double s0 = 4.0, r = 0.25;
  // Records: t = 0, 0.5, then at each whole second predicted + updated, at each half a plain.
  ASSERT_EQ(s.records.size(), 1u + 10u + 2u * 10u);
  int k = 0;  // updates so far
  for (size_t i = 0; i < s.records.size(); ++i) {
    const CovarianceRecord& rec = s.records[i];
    const double var = rec.sigma(0) * rec.sigma(0);
    if (rec.kind == Kind::kUpdated) ++k;
    const double want = s0 * r / (r + k * s0);  // sigma^2 after k updates
    EXPECT_LE(Rel(var, want), 1e-12) << "t = " << rec.time << " k = " << k;
    const bool whole = rec.time == std::floor(rec.time) && rec.time > 0;
    EXPECT_EQ(rec.kind, !whole ? Kind::kPropagated
                               : (i + 1 < s.records.size() && s.records[i + 1].time == rec.time
                                      ? Kind::kPredicted
                                      : Kind::kUpdated))
        << rec.time;
  }
  EXPECT_EQ(k, 10);
  // The budget runs through the updates (tests/test_aided_budget.cpp): P0 and the fixes' noise.
  ASSERT_EQ(s.budget_sources.size(), 2u);
  EXPECT_EQ(s.budget_sources[1].name, "meas:z");
  EXPECT_TRUE(s.warnings.empty());
}

TEST(AidedAnalysis, StartStopAndAnUpdateAtTimeZero) {
  const LoadedModel m =
      LoadModelString(RandomConstant("    period: 2.0\n    start: 0\n    stop: 6.5\n"));
  CovarianceAnalysisOptions o;
  o.record_interval = 1.0;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.updates[0].updates, 4);  // t = 0, 2, 4, 6
  ASSERT_GE(s.records.size(), 2u);
  EXPECT_EQ(s.records[0].kind, Kind::kPredicted);
  EXPECT_EQ(s.records[0].sigma(0), 2.0);
  EXPECT_EQ(s.records[1].kind, Kind::kUpdated);
  EXPECT_EQ(s.records[1].time, 0.0);
  EXPECT_LE(Rel(s.records[1].sigma(0) * s.records[1].sigma(0), 4.0 * 0.25 / (0.25 + 4.0)),
            1e-12);
  EXPECT_LE(Rel(s.P(0, 0), 4.0 * 0.25 / (0.25 + 4 * 4.0)), 1e-12);  // nothing after t = 6
  EXPECT_EQ(s.records.back().time, 10.0);
  EXPECT_EQ(s.records.back().kind, Kind::kPropagated);
  // Another measurement's epochs after the stop do not revive it.
  const LoadedModel two = LoadModelString(
      RandomConstant("    period: 2.0\n    start: 0\n    stop: 6.5\n") +
      "  - {name: w, states: {c.x: 1.0}, sigma: 10.0, period: 1.0}\n");
  const CovarianceAnalysisSummary t = AnalyzeCovariance(two, o);
  ASSERT_EQ(t.updates.size(), 2u);
  EXPECT_EQ(t.updates[0].updates, 4);
  EXPECT_EQ(t.updates[1].updates, 10);
}

// The walk + Gauss-Markov model of the analysis tests with z = x + y (sigma 0.7) every 1.5 s
// (3 steps) and an outage, against the discrete Kalman recursion with the exact Phi and Qd of
// the two scalar processes and the dense Joseph form.
TEST(AidedAnalysis, WalkAndGaussMarkovMatchADenseKalmanRecursion) {
  const std::string yaml = std::string(test::kWalkAndGmModel) + R"(measurements:
  - name: sum
    states: {walk.x: 1.0, gm.y: 1.0}
    sigma: 0.7
    period: 1.5
    outages: [[4.0, 6.1]]
)";
  const LoadedModel m = LoadModelString(yaml);
  CovarianceAnalysisOptions o;
  o.record_interval = 0.5;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.updates[0].updates, 4);  // 1.5, 3, 7.5, 9 (4.5 and 6 inside the outage)
  EXPECT_EQ(s.updates[0].skipped, 2);

  const double dt = 0.5;
  Eigen::Matrix2d Phi = Eigen::Matrix2d::Zero(), Qd = Eigen::Matrix2d::Zero();
  Phi(0, 0) = 1.0;
  Phi(1, 1) = std::exp(-0.5 * dt);
  Qd(0, 0) = 0.3 * dt;
  Qd(1, 1) = 0.8 * (1 - std::exp(-dt));  // (q tau / 2)(1 - e^{-2 dt / tau}), tau = 2
  Eigen::Matrix2d P = Eigen::Vector2d(4.0, 0.01).asDiagonal();
  const Eigen::RowVector2d H(1.0, 1.0);
  const double R = 0.49;
  std::vector<std::pair<double, Eigen::Vector2d>> want{{0.0, P.diagonal()}};
  for (int k = 1; k <= 20; ++k) {
    P = Phi * P * Phi.transpose() + Qd;
    const double t = k * dt;
    if (k % 3 == 0 && !(t >= 4.0 && t <= 6.1)) {
      want.emplace_back(t, P.diagonal());
      const double S = (H * P * H.transpose())(0, 0) + R;
      const Eigen::Vector2d K = P * H.transpose() / S;
      const Eigen::Matrix2d A = Eigen::Matrix2d::Identity() - K * H;
      P = A * P * A.transpose() + K * R * K.transpose();
    }
    want.emplace_back(t, P.diagonal());
  }
  ASSERT_EQ(s.records.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(s.records[i].time, want[i].first);
    for (int j = 0; j < 2; ++j)
      EXPECT_LE(Rel(s.records[i].sigma(j) * s.records[i].sigma(j), want[i].second(j)), 1e-12)
          << "t = " << want[i].first << " state " << j;
  }
  EXPECT_LE(Rel(s.P(0, 1), P(0, 1)), 1e-12);
}

// Inside an outage the random walk's variance grows exactly as unaided: P(t0) + q (t - t0).
TEST(AidedAnalysis, OutageGrowsAsTheUnaidedClosedForm) {
  const std::string yaml = R"(name: walk
dt: 0.5
duration: 30
blocks:
  - name: w
    type: custom
    states: [x]
    F: [[0.0]]
    G: [[1.0]]
    Qc: [[0.3]]
    initial_sigma: [2.0]
measurements:
  - name: z
    states: {w.x: 1.0}
    sigma: 1.0
    period: 1.0
    outages: [[10.5, 20.5]]
)";
  CovarianceAnalysisOptions o;
  o.record_interval = 0.5;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(LoadModelString(yaml), o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.updates[0].updates, 20);
  EXPECT_EQ(s.updates[0].skipped, 10);  // 11, ..., 20
  double p10 = -1;
  for (const CovarianceRecord& r : s.records)
    if (r.time == 10.0 && r.kind == Kind::kUpdated) p10 = r.sigma(0) * r.sigma(0);
  ASSERT_GT(p10, 0);
  int inside = 0;
  for (const CovarianceRecord& r : s.records)
    if (r.time > 10.0 && r.time <= 21.0 && r.kind != Kind::kUpdated) {
      EXPECT_EQ(r.kind, r.time < 21.0 ? Kind::kPropagated : Kind::kPredicted) << r.time;
      EXPECT_LE(Rel(r.sigma(0) * r.sigma(0), p10 + 0.3 * (r.time - 10.0)), 1e-12) << r.time;
      ++inside;
    }
  EXPECT_EQ(inside, 22);  // 10.5, 11, ..., 21 (the predicted one at 21)
}

// A measurement with a full R (the JosephUpdater) equals its whitened form z' = L^{-1} z,
// H' = L^{-1} H, R' = I (R = L L^T), which runs as sequential scalar updates.
TEST(AidedAnalysis, SequentialScalarAgreesWithFullRJoseph) {
  const std::string full = covprop_test::ThreeStateModelWithFullR();
  const std::string white = covprop_test::ThreeStateModelWhitened();
  const LoadedModel mf = LoadModelString(full), mw = LoadModelString(white);
  ASSERT_FALSE(mf.measurements[0].DiagonalR());
  ASSERT_TRUE(mw.measurements[0].DiagonalR());
  CovarianceAnalysisOptions o;
  const CovarianceAnalysisSummary a = AnalyzeCovariance(mf, o), b = AnalyzeCovariance(mw, o);
  ASSERT_EQ(a.status, Status::kSuccess);
  ASSERT_EQ(b.status, Status::kSuccess);
  EXPECT_EQ(a.updates[0].updates, 10);
  EXPECT_LE((a.P - b.P).norm() / a.P.norm(), 1e-12);
  ASSERT_EQ(a.records.size(), b.records.size());
  for (size_t i = 0; i < a.records.size(); ++i)
    EXPECT_LE((a.records[i].sigma - b.records[i].sigma).norm() / a.records[i].sigma.norm(),
              1e-12);
  // And the update did something: P is far below the unaided one.
  o.apply_updates = false;
  EXPECT_LT(b.P(0, 0), 0.5 * AnalyzeCovariance(mw, o).P(0, 0));
}

std::string ModelPath(const std::string& name) {
  return std::string(COVPROP_SOURCE_DIR) + "/examples/models/" + name + ".yaml";
}

TEST(AidedAnalysis, Ins69GnssIsSymmetricPsdAndBoundedByTheFixes) {
  const LoadedModel m = LoadModelFile(ModelPath("ins69_gnss"));
  ASSERT_EQ(m.num_states(), 69);
  ASSERT_EQ(m.measurements.size(), 1u);
  EXPECT_EQ(m.measurements[0].kind, "position_fix");
  CovarianceAnalysisOptions o;
  o.duration = 1900;
  o.record_interval = 1;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.updates[0].updates, 1900 - 60);
  EXPECT_EQ(s.updates[0].skipped, 60);
  EXPECT_EQ(s.P, s.P.transpose());  // exactly symmetric
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(s.P);
  EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-12 * eig.eigenvalues().maxCoeff());
  // Position sigmas after a fix are below the fix's own sigma; in the outage they grow.
  double before = 0, in_outage = 0, after = 0, last = 0;
  for (const CovarianceRecord& r : s.records) {
    if (r.time > 1799 && r.time < 1860) {  // the outage: growing at every record
      EXPECT_GT(r.sigma(0), last) << r.time;
      EXPECT_EQ(r.kind, Kind::kPropagated) << r.time;
    }
    last = r.sigma(0);
    if (r.kind == Kind::kUpdated) {
      EXPECT_LT(r.sigma(0), 3.0) << r.time;
      EXPECT_LT(r.sigma(2), 5.0) << r.time;
    }
    if (r.time == 1799 && r.kind == Kind::kUpdated) before = r.sigma(0);
    if (r.time == 1859) in_outage = r.sigma(0);
    if (r.time == 1860 && r.kind == Kind::kUpdated) after = r.sigma(0);
  }
  EXPECT_GT(in_outage, before);
  EXPECT_LT(after, in_outage);
  // Unaided the position drifts far beyond the fixes' sigma.
  o.apply_updates = false;
  EXPECT_GT(std::sqrt(AnalyzeCovariance(m, o).P(0, 0)), 10 * std::sqrt(s.P(0, 0)));
}

TEST(AidedAnalysis, NoUpdatesIsBitwiseTheUnaidedRun) {
  const std::string plain = test::kWalkAndGmModel;
  const std::string aided = plain + R"(measurements:
  - {name: z, states: {walk.x: 1.0}, sigma: 0.1, period: 0.5}
)";
  CovarianceAnalysisOptions o;
  o.record_interval = 0.5;
  const CovarianceAnalysisSummary a = AnalyzeCovariance(LoadModelString(plain), o);
  o.apply_updates = false;
  const CovarianceAnalysisSummary b = AnalyzeCovariance(LoadModelString(aided), o);
  EXPECT_TRUE(b.updates.empty());
  EXPECT_EQ(a.P, b.P);
  ASSERT_EQ(a.records.size(), b.records.size());
  for (size_t i = 0; i < a.records.size(); ++i) {
    EXPECT_EQ(a.records[i].time, b.records[i].time);
    EXPECT_EQ(a.records[i].sigma, b.records[i].sigma);
    EXPECT_EQ(b.records[i].kind, Kind::kPropagated);
  }
  ASSERT_EQ(a.budget_records.size(), b.budget_records.size());
  for (size_t i = 0; i < a.budget_records.size(); ++i)
    EXPECT_EQ(a.budget_records[i].variances, b.budget_records[i].variances);
  EXPECT_EQ(a.warnings, b.warnings);
}

// Schmidt-Kalman: a random walk a and a Gauss-Markov c estimated, a random-constant bias b
// considered; z1 = a + b every second (diagonal R: scalar updates), z2 = (a + c, c) every 2 s
// with a full R. Against a dense recursion here with the gain's consider row zeroed and the
// product Joseph form.
TEST(AidedAnalysis, ConsiderStatesMatchADenseSchmidtKalmanRecursion) {
  const std::string yaml = R"(name: sk
dt: 0.5
duration: 8
blocks:
  - name: nav
    type: custom
    states: [a, c]
    F: [[0.0, 0.0], [0.0, -0.5]]
    G: [[1.0, 0.0], [0.0, 1.0]]
    Qc: [[0.1, 0.0], [0.0, 0.2]]
    initial_sigma: [2.0, 0.5]
  - name: bias
    type: custom
    states: [b]
    F: [[0.0]]
    initial_sigma: [1.0]
measurements:
  - {name: z1, states: {nav.a: 1.0, bias.b: 1.0}, sigma: 0.5, period: 1.0}
  - name: z2
    rows: [{states: {nav.a: 1.0, nav.c: 1.0}}, {states: {nav.c: 1.0}}]
    R: [[1.0, 0.3], [0.3, 2.0]]
    period: 2.0
)";
  const LoadedModel m = LoadModelString(yaml);
  CovarianceAnalysisOptions o;
  o.record_interval = 0.5;
  o.consider_states = {"bias"};
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.consider_states, (std::vector<Eigen::Index>{2}));
  EXPECT_EQ(s.updates[0].updates, 8);
  EXPECT_EQ(s.updates[1].updates, 4);

  const double dt = 0.5;
  Eigen::Matrix3d Phi = Eigen::Vector3d(1.0, std::exp(-0.5 * dt), 1.0).asDiagonal();
  Eigen::Matrix3d Qd = Eigen::Vector3d(0.1 * dt, 0.2 * (1 - std::exp(-dt)), 0.0).asDiagonal();
  Eigen::Matrix3d P = Eigen::Vector3d(4.0, 0.25, 1.0).asDiagonal();
  auto schmidt = [&P](const Matrix& H, const Matrix& R) {
    const Matrix S = H * P * H.transpose() + R;
    Matrix K = P * H.transpose() * S.inverse();
    K.row(2).setZero();  // the consider state
    const Matrix A = Matrix::Identity(3, 3) - K * H;
    P = A * P * A.transpose() + K * R * K.transpose();
  };
  Matrix H1(1, 3), H2(2, 3), R1(1, 1), R2(2, 2);
  H1 << 1, 0, 1;
  H2 << 1, 1, 0, 0, 1, 0;
  R1 << 0.25;
  R2 << 1.0, 0.3, 0.3, 2.0;
  for (int k = 1; k <= 16; ++k) {
    P = Phi * P * Phi.transpose() + Qd;
    if (k % 2 == 0) schmidt(H1, R1);
    if (k % 4 == 0) schmidt(H2, R2);
  }
  EXPECT_LE((s.P - Matrix(P)).norm() / P.norm(), 1e-12);
  EXPECT_NEAR(s.P(2, 2), 1.0, 1e-15);  // a considered random constant keeps its variance
  EXPECT_EQ(s.P, s.P.transpose());
  // Estimating the bias too does better on a than considering it.
  o.consider_states.clear();
  const CovarianceAnalysisSummary full = AnalyzeCovariance(m, o);
  EXPECT_LT(full.P(0, 0), s.P(0, 0));
  EXPECT_LT(full.P(2, 2), 0.5);
  // A single state name works as well; an unknown one is bad input.
  o.consider_states = {"bias.b"};
  EXPECT_EQ(AnalyzeCovariance(m, o).P, s.P);
  o.consider_states = {"nav.q"};
  EXPECT_THROW(AnalyzeCovariance(m, o), InputError);
}

TEST(AidedAnalysis, EpochsOffTheStepGridAreInputErrors) {
  for (const std::string schedule : {"    period: 0.3\n", "    period: 1.0\n    start: 0.1\n"}) {
    const LoadedModel m = LoadModelString(RandomConstant(schedule));
    try {
      AnalyzeCovariance(m, CovarianceAnalysisOptions{});
      ADD_FAILURE() << schedule;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind("CovarianceAnalysisOptions: measurement 'z': ", 0), 0u) << msg;
      EXPECT_NE(msg.find("whole number"), std::string::npos) << msg;
    }
    CovarianceAnalysisOptions o;
    o.apply_updates = false;  // without updates the schedule does not matter
    EXPECT_EQ(AnalyzeCovariance(m, o).status, Status::kSuccess);
  }
}


// Explicit times (`times:`): a random constant measured at irregular epochs still follows
// sigma^2 = s0 r / (r + k s0) after k updates; times merged with a period take a shared
// epoch once; a time off the dt grid is an InputError.
TEST(AidedAnalysisTimes, RandomConstantAtExplicitTimes) {
  const LoadedModel m = LoadModelString(RandomConstant("    times: [0.5, 1.25, 3.0, 7.5, 12.0]\n"));
  CovarianceAnalysisOptions o;
  o.record_interval = 0.25;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.updates[0].updates, 4);  // 12.0 lies after the 10 s analysis
  const double s0 = 4.0, r = 0.25;
  const std::vector<double> times = {0.5, 1.25, 3.0, 7.5};
  int k = 0;
  for (const CovarianceRecord& rec : s.records) {
    if (rec.kind == Kind::kUpdated) {
      ASSERT_LT(static_cast<size_t>(k), times.size());
      EXPECT_EQ(rec.time, times[static_cast<size_t>(k)]);
      ++k;
    }
    const double want = s0 * r / (r + k * s0);
    EXPECT_LE(Rel(rec.sigma(0) * rec.sigma(0), want), 1e-12) << rec.time;
  }
  EXPECT_EQ(k, 4);
}

TEST(AidedAnalysisTimes, TimesAndPeriodMergeAndStopApplies) {
  // Period 2 from 2 (2, 4, 6, 8, 10) and times 1, 2, 3.5: 2 is taken once; stop 8.5 drops 10.
  const LoadedModel m = LoadModelString(
      RandomConstant("    period: 2.0\n    times: [1.0, 2.0, 3.5]\n    stop: 8.5\n"));
  CovarianceAnalysisOptions o;
  o.record_interval = 0.25;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.updates[0].updates, 6);  // 1, 2, 3.5, 4, 6, 8
  const double s0 = 4.0, r = 0.25;
  EXPECT_LE(Rel(s.P(0, 0), s0 * r / (r + 6 * s0)), 1e-12);
  // The steady state needs a period: times only is an error, times beside a period a warning.
  EXPECT_THROW(PeriodicModelMeasurements(LoadModelString(RandomConstant("    times: [1.0]\n"))),
               InputError);
  const PeriodicMeasurements pm = PeriodicModelMeasurements(m);
  EXPECT_EQ(pm.period, 2.0);
  bool warned = false;
  for (const std::string& w : pm.warnings)
    warned |= w.find("explicit times are ignored") != std::string::npos;
  EXPECT_TRUE(warned);
  // Off the grid (dt 0.25).
  const LoadedModel off = LoadModelString(RandomConstant("    times: [1.0, 2.1]\n"));
  try {
    AnalyzeCovariance(off, o);
    ADD_FAILURE() << "no error for a time off the grid";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("time 2.1 must be a whole number of dt"),
              std::string::npos)
        << e.what();
  }
}

// Coloured measurement noise (eq. 4.87): z = p + b + v with b a first-order Gauss-Markov
// shaping filter (`add: [b.y]`) and p a random walk, against a dense recursion over [p, b]
// written here (closed-form Phi and Q_d, dense Kalman gain and Joseph form).
TEST(AidedAnalysisColouredNoise, PositionWithGaussMarkovNoiseMatchesDenseAugmentedFilter) {
  const std::string yaml = R"(name: coloured
dt: 0.5
duration: 20
blocks:
  - name: pos
    type: custom
    states: [p]
    F: [[0.0]]
    G: [[1.0]]
    Qc: [[0.2]]
    initial_sigma: [3.0]
  - {name: b, type: gauss_markov, sigma: 0.8, tau: 4.0}
measurements:
  - name: fix
    states: {pos.p: 1.0}
    add: [b.y]
    sigma: 0.5
    period: 1.0
    outages: [[6.5, 9.5]]
)";
  const LoadedModel m = LoadModelString(yaml);
  ASSERT_EQ(m.measurements.size(), 1u);
  ASSERT_EQ(m.measurements[0].rows[0].columns.size(), 2u);  // H augmented by the output row
  CovarianceAnalysisOptions o;
  o.record_interval = 0.5;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.updates[0].updates, 17);  // 1..20 without 7, 8, 9
  EXPECT_EQ(s.updates[0].skipped, 3);

  const double dt = 0.5, tau = 4.0, sb = 0.8, q = 0.2, r = 0.25;
  const double phi = std::exp(-dt / tau);
  Eigen::Matrix2d Phi = Eigen::Matrix2d::Zero(), Qd = Eigen::Matrix2d::Zero();
  Phi(0, 0) = 1.0;
  Phi(1, 1) = phi;
  Qd(0, 0) = q * dt;
  Qd(1, 1) = sb * sb * (1 - phi * phi);
  Eigen::Matrix2d P = Eigen::Matrix2d::Zero();
  P(0, 0) = 9.0;
  P(1, 1) = sb * sb;  // the stationary P0 of the shaping filter
  const Eigen::RowVector2d H(1.0, 1.0);
  size_t rec = 1;  // records[0] is t = 0
  for (int k = 1; k <= 40; ++k) {
    P = Phi * P * Phi.transpose() + Qd;
    const double t = k * dt;
    const bool epoch = std::fmod(t, 1.0) == 0.0 && !(t >= 6.5 && t <= 9.5);
    if (epoch) {
      ASSERT_EQ(s.records[rec].kind, Kind::kPredicted) << t;
      for (int i = 0; i < 2; ++i)
        EXPECT_LE(Rel(s.records[rec].sigma(i), std::sqrt(P(i, i))), 1e-12) << t;
      ++rec;
      const double S = (H * P * H.transpose())(0, 0) + r;
      const Eigen::Vector2d K = P * H.transpose() / S;
      const Eigen::Matrix2d A = Eigen::Matrix2d::Identity() - K * H;
      P = A * P * A.transpose() + r * K * K.transpose();
    }
    ASSERT_LT(rec, s.records.size());
    EXPECT_EQ(s.records[rec].time, t);
    for (int i = 0; i < 2; ++i)
      EXPECT_LE(Rel(s.records[rec].sigma(i), std::sqrt(P(i, i))), 1e-12) << t << " " << i;
    ++rec;
  }
  EXPECT_EQ(rec, s.records.size());
  EXPECT_LE(Rel(s.P(0, 1), P(0, 1)), 1e-11);
}

}  // namespace
}  // namespace covprop
