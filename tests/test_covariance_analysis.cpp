// Tests of covprop::AnalyzeCovariance, the library call behind `covprop analyze`: sigmas
// against closed forms (random walk sigma^2 = sigma0^2 + q t, first-order Gauss-Markov, a
// discrete AR(1) recursion), the error budget (parts sum to the propagated variance, each part
// its closed form), progress and cancellation, a trajectory run of the INS model, statuses for
// numerical outcomes and InputError for bad options.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/models/trajectory.hpp"
#include "walk_and_gm_model.hpp"

namespace covprop {
namespace {

const char* const kModel = test::kWalkAndGmModel;
using test::GmNoisePart;
using test::GmP0Part;
using test::GmVar;
using test::WalkVar;

// A one-state continuous model dx = f x dt + dw, E[w w'] = q.
LinearModel Scalar(double f, double q) {
  LinearModel m;
  m.states.AddBlock("s", {"x"});
  m.F = Matrix::Constant(1, 1, f);
  m.G = Matrix::Identity(1, 1);
  m.Qc = Matrix::Constant(1, 1, q);
  m.noise_names = {"s.w"};
  m.H = Matrix(0, 1);
  m.R = Matrix(0, 0);
  return m;
}

CovarianceAnalysisOptions Opts(double duration, double dt, double record = 0.0) {
  CovarianceAnalysisOptions o;
  o.duration = duration;
  o.dt = dt;
  o.record_interval = record;
  return o;
}

TEST(CovarianceAnalysis, RandomWalkAndGaussMarkovClosedForms) {
  const LoadedModel m = LoadModelString(kModel, "walk.yaml");
  CovarianceAnalysisOptions o;  // duration and dt from the file: 10 s of 0.5 s
  o.record_interval = 1.0;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.method, CovarianceAnalysisMethod::kVanLoanBlockPredict);
  EXPECT_EQ(s.duration, 10.0);
  EXPECT_EQ(s.dt, 0.5);
  EXPECT_EQ(s.steps, 20);
  EXPECT_EQ(s.steps_done, 20);
  EXPECT_EQ(s.record_stride, 2);
  EXPECT_EQ(s.discretizations, 1);
  EXPECT_EQ(s.state_names, (std::vector<std::string>{"walk.x", "gm.y"}));
  EXPECT_EQ(s.state_units, (std::vector<std::string>{"m", "m/s"}));
  EXPECT_EQ(s.navigation_states, (std::vector<Eigen::Index>{0, 1}));  // no ins block: all
  ASSERT_EQ(s.records.size(), 11u);
  for (size_t k = 0; k < s.records.size(); ++k) {
    const double t = static_cast<double>(k);
    EXPECT_EQ(s.records[k].time, t);
    EXPECT_NEAR(s.records[k].sigma(0) / std::sqrt(WalkVar(t)), 1.0, 1e-13) << t;
    EXPECT_NEAR(s.records[k].sigma(1) / std::sqrt(GmVar(t)), 1.0, 1e-12) << t;
  }
  EXPECT_NEAR(s.P(0, 0) / WalkVar(10), 1.0, 1e-13);
  EXPECT_NEAR(s.P(1, 1) / GmVar(10), 1.0, 1e-12);
  EXPECT_EQ(s.P(0, 1), 0.0);
}

TEST(CovarianceAnalysis, ErrorBudgetPartsSumToTheTotalAndMatchTheirClosedForms) {
  const LoadedModel m = LoadModelString(kModel, "walk.yaml");
  CovarianceAnalysisOptions o;
  o.record_interval = 0.5;
  o.budget_every_records = 4;  // epochs at t = 0, 2, 4, ..., 10
  const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.budget_stride, 4);
  ASSERT_EQ(s.budget_records.size(), 6u);
  EXPECT_LT(s.budget_check, 1e-12);
  std::vector<std::string> names;
  for (const BudgetSource& src : s.budget_sources) names.push_back(src.name);
  EXPECT_EQ(names, (std::vector<std::string>{"P0:walk", "P0:gm", "noise:walk", "noise:gm"}));
  for (size_t e = 0; e < s.budget_records.size(); ++e) {
    const ErrorBudgetRecord& br = s.budget_records[e];
    const double t = 2.0 * static_cast<double>(e);
    EXPECT_EQ(br.time, t);
    ASSERT_EQ(br.variances.rows(), 2);
    ASSERT_EQ(br.variances.cols(), 4);
    // The parts of each state sum to its propagated variance (the record at the same time).
    const CovarianceRecord& rec = s.records[4 * e];
    ASSERT_EQ(rec.time, t);
    for (Eigen::Index i = 0; i < 2; ++i)
      EXPECT_NEAR(br.variances.row(i).sum() / (rec.sigma(i) * rec.sigma(i)), 1.0, 1e-10);
    EXPECT_NEAR(br.variances(0, 0), 4.0, 1e-12);
    EXPECT_NEAR(br.variances(0, 2), 0.3 * t, 1e-12);
    EXPECT_NEAR(br.variances(1, 1), GmP0Part(t), 1e-14);
    EXPECT_NEAR(br.variances(1, 3), GmNoisePart(t), 1e-12);
    EXPECT_NEAR(br.variances(0, 1), 0.0, 1e-15);  // the other block's sources do not reach it
    EXPECT_NEAR(br.variances(1, 0), 0.0, 1e-15);
  }
  // Without the budget nothing of it is filled in, and the sigmas do not change.
  o.error_budget = false;
  const CovarianceAnalysisSummary plain = AnalyzeCovariance(m, o);
  EXPECT_TRUE(plain.budget_sources.empty());
  EXPECT_TRUE(plain.budget_records.empty());
  EXPECT_EQ(plain.budget_stride, 0);
  EXPECT_EQ(plain.P, s.P);
}

TEST(CovarianceAnalysis, GaussMarkovFromALinearModelOverManySteps) {
  const double tau = 50.0, q = 2e-3, p0 = 0.5;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(
      Scalar(-1.0 / tau, q), Matrix::Constant(1, 1, p0), EquationKind::kContinuous,
      Opts(300.0, 0.01));
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.steps, 30000);
  EXPECT_EQ(s.record_stride, 30);  // about 1000 records: ceil(30000 / 1000)
  ASSERT_EQ(s.records.size(), 1001u);
  for (const CovarianceRecord& r : s.records) {
    const double e = std::exp(-2.0 * r.time / tau);
    const double exact = e * p0 + 0.5 * q * tau * (1 - e);
    EXPECT_NEAR(r.sigma(0) * r.sigma(0) / exact, 1.0, 1e-10) << r.time;
  }
  EXPECT_EQ(s.state_names, std::vector<std::string>{"s.x"});
  EXPECT_EQ(s.state_units, std::vector<std::string>{""});
}

TEST(CovarianceAnalysis, DiscreteModelUsesItsOwnRecursion) {
  // x_{k+1} = a x_k + w_k, E[w w'] = q: P_k = a^{2k} P0 + q (1 - a^{2k}) / (1 - a^2).
  const double a = 0.9, q = 0.19, p0 = 3.0;
  const CovarianceAnalysisSummary s =
      AnalyzeCovariance(Scalar(a, q), Matrix::Constant(1, 1, p0), EquationKind::kDiscrete,
                        Opts(40.0, 1.0, 1.0));
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.method, CovarianceAnalysisMethod::kDiscreteModel);
  EXPECT_TRUE(s.budget_records.empty());  // the budget needs a continuous model
  ASSERT_EQ(s.records.size(), 41u);
  for (size_t k = 0; k < s.records.size(); ++k) {
    const double a2k = std::pow(a * a, static_cast<double>(k));
    const double exact = a2k * p0 + q * (1 - a2k) / (1 - a * a);
    EXPECT_NEAR(s.records[k].sigma(0) * s.records[k].sigma(0) / exact, 1.0, 1e-13) << k;
  }
}

TEST(CovarianceAnalysis, ProgressIsMonotoneAndEndsAtOne) {
  std::vector<double> seen;
  CovarianceAnalysisOptions o = Opts(5000.0, 1.0);
  o.progress = [&seen](double f) { seen.push_back(f); };
  const CovarianceAnalysisSummary s =
      AnalyzeCovariance(Scalar(0.0, 1.0), Matrix::Identity(1, 1), EquationKind::kContinuous, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  // Before steps 1024, 2048, 3072 and 4096 (steps done / steps), then 1 at the end.
  ASSERT_EQ(seen.size(), 5u);
  for (size_t k = 0; k + 1 < seen.size(); ++k) {
    EXPECT_EQ(seen[k], (1024.0 * static_cast<double>(k + 1) - 1) / 5000.0);
    EXPECT_LT(seen[k], seen[k + 1]);
  }
  EXPECT_EQ(seen.back(), 1.0);
}

TEST(CovarianceAnalysis, CancellationHookKeepsTheLastCompleteRecord) {
  const double q = 0.25, p0 = 1.0, dt = 0.5;
  int polls = 0;
  CovarianceAnalysisOptions o = Opts(5000.0, dt, 10.0);  // a record every 20 steps
  o.cancel_requested = [&polls]() { return ++polls == 3; };  // before steps 1, 1024, 2048
  std::vector<double> seen;
  o.progress = [&seen](double f) { seen.push_back(f); };
  const CovarianceAnalysisSummary s =
      AnalyzeCovariance(Scalar(0.0, q), Matrix::Constant(1, 1, p0), EquationKind::kContinuous, o);
  EXPECT_EQ(s.status, Status::kCancelled);
  EXPECT_NE(s.message.find("cancelled"), std::string::npos) << s.message;
  EXPECT_EQ(s.steps, 10000);
  EXPECT_EQ(s.steps_done, 2047);
  EXPECT_EQ(seen.size(), 1u);  // no final 1.0: the run did not complete
  // Records every 20 steps up to the last complete one, step 2040 (t = 1020).
  ASSERT_EQ(s.records.size(), 2040u / 20 + 1);
  EXPECT_EQ(s.records.back().time, 1020.0);
  for (const CovarianceRecord& r : s.records)
    EXPECT_NEAR(r.sigma(0) * r.sigma(0) / (p0 + q * r.time), 1.0, 1e-12) << r.time;
  EXPECT_NEAR(s.P(0, 0) / (p0 + q * 2047 * dt), 1.0, 1e-12);
}

TEST(CovarianceAnalysis, ProcessWideCancellationStopsBeforeTheFirstStep) {
  RequestCancellation();
  const CovarianceAnalysisSummary s = AnalyzeCovariance(
      Scalar(0.0, 1.0), Matrix::Identity(1, 1), EquationKind::kContinuous, Opts(10.0, 1.0));
  ResetCancellation();
  EXPECT_EQ(s.status, Status::kCancelled);
  EXPECT_EQ(s.steps_done, 0);
  ASSERT_EQ(s.records.size(), 1u);
  EXPECT_EQ(s.records[0].sigma(0), 1.0);
  EXPECT_EQ(s.P, Matrix::Identity(1, 1));
}

TEST(CovarianceAnalysis, AnUnstableModelOverflowsAsAStatus) {
  CovarianceAnalysisSummary s;
  ASSERT_NO_THROW(s = AnalyzeCovariance(Scalar(60.0, 1.0), Matrix::Identity(1, 1),
                                        EquationKind::kContinuous, Opts(100.0, 1.0)));
  EXPECT_EQ(s.status, Status::kOverflow);
  EXPECT_NE(s.message.find("overflowed"), std::string::npos) << s.message;
  EXPECT_LT(s.steps_done, s.steps);
  EXPECT_TRUE(s.P.allFinite());  // the last complete step
}

std::string Trajectory(double yaw, double fx) {
  const double lat = M_PI / 4, omega = 7.292115e-5, g = 9.80665;
  std::ostringstream s;
  s.precision(17);
  s << "time,f_x,f_y,f_z,w_x,w_y,w_z,roll,pitch,yaw,v_N,v_E,v_D,lat,lon,h\n";
  for (int k = 0; k <= 4; ++k) {
    const double wn = omega * std::cos(lat), wd = -omega * std::sin(lat);
    s << 0.5 * k << "," << fx << ",0," << -g << "," << std::cos(yaw) * wn << ","
      << -std::sin(yaw) * wn << "," << wd << ",0,0," << yaw << ",0,0,0," << lat << ",0,0\n";
  }
  return s.str();
}

TEST(CovarianceAnalysis, TrajectoryAtTheModelsOperatingPointReproducesTheFixedRun) {
  const LoadedModel m =
      LoadModelFile(std::string(COVPROP_SOURCE_DIR) + "/examples/models/ins69.yaml");
  const CovarianceAnalysisOptions plain_options = Opts(2.0, 0.1);
  const CovarianceAnalysisSummary plain = AnalyzeCovariance(m, plain_options);
  ASSERT_EQ(plain.status, Status::kSuccess) << plain.message;
  EXPECT_EQ(plain.navigation_states.size(), 9u);  // the ins block's states
  EXPECT_EQ(plain.state_names[static_cast<size_t>(plain.navigation_states[0])], "nav.r.N");
  for (const auto& [yaw, fx, same] : {std::tuple{0.0, 0.0, true}, {M_PI / 2, 3.0, false}}) {
    CovarianceAnalysisOptions o = plain_options;
    std::istringstream in(Trajectory(yaw, fx));
    o.trajectory = ReadTrajectory(in, "trajectory");
    const CovarianceAnalysisSummary s = AnalyzeCovariance(m, o);
    ASSERT_EQ(s.status, Status::kSuccess) << s.message;
    EXPECT_EQ(s.discretizations, 4);  // rows at 0, 0.5, 1 and 1.5 s hold during the run
    EXPECT_LT(s.budget_check, 1e-9);
    const auto v_east = static_cast<Eigen::Index>(
        std::find(s.state_names.begin(), s.state_names.end(), "nav.v.E") - s.state_names.begin());
    const double ratio = s.records.back().sigma(v_east) / plain.records.back().sigma(v_east);
    if (same) EXPECT_NEAR(ratio, 1.0, 1e-6);
    else EXPECT_GT(std::abs(ratio - 1.0), 1e-3);  // accelerating east: scale factors act
  }
}

TEST(CovarianceAnalysis, BadInputThrowsInputError) {
  const LinearModel walk = Scalar(0.0, 1.0);
  const Matrix P0 = Matrix::Identity(1, 1);
  auto run = [&](const CovarianceAnalysisOptions& o) {
    return AnalyzeCovariance(walk, P0, EquationKind::kContinuous, o);
  };
  struct Case {
    CovarianceAnalysisOptions options;
    const char* part;  // of the message
  };
  std::vector<Case> cases = {{Opts(-1.0, 1.0), "duration"},
                             {Opts(10.0, std::nan("")), "dt"},
                             {Opts(1.3, 0.5), "whole number"},
                             {Opts(10.0, 0.5, 0.3), "record_interval"},
                             {Opts(0.0, 1.0), "duration is required"},
                             {Opts(10.0, 0.0), "dt is required"}};
  cases.push_back({Opts(10.0, 1.0), "budget_every_records"});
  cases.back().options.budget_every_records = -1;
  cases.push_back({Opts(10.0, 1.0), "num_threads"});
  cases.back().options.num_threads = -2;
  cases.push_back({Opts(10.0, 1.0), "LoadedModel"});
  std::istringstream trajectory_text(Trajectory(0.0, 0.0));
  cases.back().options.trajectory = ReadTrajectory(trajectory_text, "t");
  for (const Case& c : cases) {
    try {
      run(c.options);
      ADD_FAILURE() << "no InputError for " << c.part;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(c.part), std::string::npos) << e.what();
    }
  }
  std::string why;
  EXPECT_FALSE(Opts(1.3, 0.5).IsValid(&why));
  EXPECT_NE(why.find("duration"), std::string::npos) << why;
  EXPECT_TRUE(Opts(0.0, 0.0).IsValid(&why));  // the defaults come from a model file
  // The model and P0.
  EXPECT_THROW(AnalyzeCovariance(walk, Matrix::Identity(2, 2), EquationKind::kContinuous,
                                 Opts(1.0, 1.0)),
               InputError);
  EXPECT_THROW(AnalyzeCovariance(walk, Matrix::Constant(1, 1, std::nan("")),
                                 EquationKind::kContinuous, Opts(1.0, 1.0)),
               InputError);
  // A model file: no states, a discrete model's other dt, a trajectory without an ins block.
  const LoadedModel none = LoadModelFile(std::string(COVPROP_SOURCE_DIR) +
                                         "/examples/models/white_noise.yaml");
  EXPECT_THROW(AnalyzeCovariance(none, Opts(1.0, 1.0)), InputError);
  const LoadedModel ar = LoadModelFile(std::string(COVPROP_SOURCE_DIR) +
                                       "/examples/models/ar.yaml");  // discrete, dt: 1
  EXPECT_NO_THROW(AnalyzeCovariance(ar, Opts(10.0, 1.0)));
  EXPECT_THROW(AnalyzeCovariance(ar, Opts(10.0, 2.0)), InputError);
  CovarianceAnalysisOptions t = Opts(2.0, 0.5);
  std::istringstream in(Trajectory(0.0, 0.0));
  t.trajectory = ReadTrajectory(in, "t");
  try {
    AnalyzeCovariance(LoadModelString(kModel, "walk.yaml"), t);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ins block"), std::string::npos) << e.what();
  }
}

TEST(CovarianceAnalysis, MethodNamesRoundTrip) {
  for (auto m : {CovarianceAnalysisMethod::kVanLoanBlockPredict,
                 CovarianceAnalysisMethod::kDiscreteModel}) {
    CovarianceAnalysisMethod back = m == CovarianceAnalysisMethod::kDiscreteModel
                                        ? CovarianceAnalysisMethod::kVanLoanBlockPredict
                                        : CovarianceAnalysisMethod::kDiscreteModel;
    ASSERT_TRUE(FromString(ToString(m), &back));
    EXPECT_EQ(back, m);
  }
  CovarianceAnalysisMethod m = CovarianceAnalysisMethod::kDiscreteModel;
  EXPECT_FALSE(FromString("van-loan", &m));
  EXPECT_EQ(m, CovarianceAnalysisMethod::kDiscreteModel);
}

}  // namespace
}  // namespace covprop
