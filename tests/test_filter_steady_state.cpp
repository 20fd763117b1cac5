// Tests of covprop::FilterSteadyState (steady-state Kalman filter covariance of a model with
// measurements): closed forms of the scalar random walk (continuous P = sqrt(q r), the scalar
// discrete Riccati equation) and of the position/velocity ramp, the discrete filter against a
// hand-built Phi and Q_d, states without a steady state named (an unmeasured random walk, a
// measured random constant without noise), a stable unmeasured state that is fine, a model file,
// and InputError for bad input.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "covprop/analysis/filter_steady_state.hpp"
#include "covprop/core/error.hpp"
#include "covprop/models/model_file.hpp"

namespace covprop {
namespace {

// dx = F x dt + G dw, E[w w'] = Qc; states "m.x0", "m.x1", ...
LinearModel Model(const Matrix& F, const Matrix& G, const Matrix& Qc) {
  LinearModel m;
  std::vector<std::string> local, noises;
  for (Eigen::Index i = 0; i < F.rows(); ++i) local.push_back("x" + std::to_string(i));
  for (Eigen::Index j = 0; j < G.cols(); ++j) noises.push_back("m.w" + std::to_string(j));
  m.states.AddBlock("m", local);
  m.F = F;
  m.G = G;
  m.Qc = Qc;
  m.noise_names = noises;
  m.H = Matrix(0, F.rows());
  m.R = Matrix(0, 0);
  return m;
}

Matrix M1(double v) { return Matrix::Constant(1, 1, v); }

MeasurementSet Measure(const LinearModel& model, const std::string& state, double sigma) {
  return MakeMeasurementSet(model, {{"z", {{state, 1.0}}, sigma}});
}

FilterSteadyStateOptions Dt(double dt) {
  FilterSteadyStateOptions o;
  o.dt = dt;
  return o;
}

// Relative residual of P = A P A' - A P H'(H P H' + R)^-1 H P A' + Q, formed here.
double DiscreteResidual(const Matrix& A, const Matrix& H, const Matrix& Q, const Matrix& R,
                        const Matrix& P) {
  const Matrix W = A * P * H.transpose();
  const Matrix M = H * P * H.transpose() + R;
  const Matrix gain = W * M.inverse() * W.transpose();
  const Matrix res = A * P * A.transpose() - gain + Q - P;
  return res.norm() / ((A * P * A.transpose()).norm() + gain.norm() + Q.norm() + P.norm());
}

void ExpectPosteriorBelowPrior(const FilterSteadyStateResult& r) {
  ASSERT_EQ(r.sigma_prior.size(), r.sigma_posterior.size());
  for (Eigen::Index i = 0; i < r.sigma_prior.size(); ++i)
    EXPECT_LE(r.sigma_posterior(i), r.sigma_prior(i) * (1 + 1e-14)) << "state " << i;
  // P^- - P^+ = P^- H'(H P^- H' + R)^-1 H P^- is positive semidefinite.
  const Eigen::SelfAdjointEigenSolver<Matrix> es(r.P_prior - r.P_posterior);
  EXPECT_GE(es.eigenvalues().minCoeff(), -1e-14 * r.P_prior.norm());
}

// ---------------------------------------------------------------- closed forms

TEST(FilterSteadyState, ScalarRandomWalkContinuousIsSqrtQR) {
  const double q = 0.04, sigma = 2.0, dt = 0.5;
  const LinearModel model = Model(M1(0.0), M1(1.0), M1(q));
  const FilterSteadyStateSummary s = FilterSteadyState(
      model, EquationKind::kContinuous, Measure(model, "m.x0", sigma), Dt(dt));
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ASSERT_TRUE(s.continuous.solved);
  const double r = sigma * sigma * dt;  // spectral density of an averaging sensor
  const double P = std::sqrt(q * r);
  EXPECT_NEAR(s.continuous.P_prior(0, 0) / P, 1.0, 1e-14);
  EXPECT_NEAR(s.continuous.sigma_prior(0) / std::sqrt(P), 1.0, 1e-14);
  EXPECT_EQ(s.continuous.P_posterior(0, 0), s.continuous.P_prior(0, 0));
  EXPECT_NEAR(s.continuous.K(0, 0) / (P / r), 1.0, 1e-14);  // K = P H' R^-1
  EXPECT_LT(s.continuous.riccati.relative_residual, 1e-15);
  EXPECT_EQ(s.dt, dt);
  EXPECT_EQ(s.state_names, std::vector<std::string>{"m.x0"});
  EXPECT_EQ(s.measurement_names, std::vector<std::string>{"z"});
}

TEST(FilterSteadyState, ScalarRandomWalkDiscreteClosedForm) {
  const double q = 0.04, sigma = 2.0, dt = 0.5;
  const LinearModel model = Model(M1(0.0), M1(1.0), M1(q));
  const FilterSteadyStateSummary s = FilterSteadyState(
      model, EquationKind::kContinuous, Measure(model, "m.x0", sigma), Dt(dt));
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ASSERT_TRUE(s.discrete.solved);
  // P = P - P^2 / (P + r) + qd  =>  P^2 - qd P - qd r = 0.
  const double qd = q * dt, r = sigma * sigma;
  const double prior = 0.5 * (qd + std::sqrt(qd * qd + 4 * qd * r));
  const double posterior = prior * r / (prior + r);
  EXPECT_NEAR(s.discrete.P_prior(0, 0) / prior, 1.0, 1e-14);
  EXPECT_NEAR(s.discrete.P_posterior(0, 0) / posterior, 1.0, 1e-14);
  EXPECT_NEAR(s.discrete.sigma_posterior(0) / std::sqrt(posterior), 1.0, 1e-14);
  ExpectPosteriorBelowPrior(s.discrete);
  EXPECT_LT(s.discrete.sigma_posterior(0), s.discrete.sigma_prior(0));
  // The filtered covariance is the prior minus the update: P^- - P^+ = P^- (1 - r/(P^- + r)).
  EXPECT_NEAR(posterior, prior - prior * prior / (prior + r), 1e-15 * prior);
}

TEST(FilterSteadyState, RampContinuousClosedForm) {
  // Position and velocity, the velocity a random walk, position measured:
  // P11 = sqrt(2) q^1/4 r^3/4, P12 = sqrt(q r), P22 = sqrt(2) q^3/4 r^1/4.
  const double q = 0.01, sigma = 3.0, dt = 2.0, r = sigma * sigma * dt;
  Matrix F(2, 2), G(2, 1);
  F << 0, 1, 0, 0;
  G << 0, 1;
  const LinearModel model = Model(F, G, M1(q));
  FilterSteadyStateOptions o = Dt(dt);
  o.discrete = false;
  const FilterSteadyStateSummary s =
      FilterSteadyState(model, EquationKind::kContinuous, Measure(model, "m.x0", sigma), o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_FALSE(s.discrete.solved);
  const Matrix& P = s.continuous.P_prior;
  EXPECT_NEAR(P(0, 0) / (std::sqrt(2.0) * std::pow(q, 0.25) * std::pow(r, 0.75)), 1.0, 1e-14);
  EXPECT_NEAR(P(0, 1) / std::sqrt(q * r), 1.0, 1e-14);
  EXPECT_EQ(P(0, 1), P(1, 0));
  EXPECT_NEAR(P(1, 1) / (std::sqrt(2.0) * std::pow(q, 0.75) * std::pow(r, 0.25)), 1.0, 1e-14);
  EXPECT_EQ(s.continuous.steady_states, (std::vector<int>{0, 1}));
  EXPECT_TRUE(s.continuous.unsteady_states.empty());
}

TEST(FilterSteadyState, RampDiscreteMatchesHandBuiltPhiAndQd) {
  const double q = 0.01, sigma = 3.0, dt = 2.0;
  Matrix F(2, 2), G(2, 1);
  F << 0, 1, 0, 0;
  G << 0, 1;
  const LinearModel model = Model(F, G, M1(q));
  FilterSteadyStateOptions o = Dt(dt);
  o.continuous = false;
  const MeasurementSet m = Measure(model, "m.x0", sigma);
  const FilterSteadyStateSummary s = FilterSteadyState(model, EquationKind::kContinuous, m, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_FALSE(s.continuous.solved);
  Matrix Phi(2, 2), Qd(2, 2);
  Phi << 1, dt, 0, 1;
  Qd << q * dt * dt * dt / 3, q * dt * dt / 2, q * dt * dt / 2, q * dt;
  const Matrix& P = s.discrete.P_prior;
  EXPECT_LT(DiscreteResidual(Phi, m.H, Qd, m.R, P), 1e-15);
  // The filtered covariance, formed here.
  const Matrix PH = P * m.H.transpose();
  const Matrix post = P - PH * (m.H * PH + m.R).inverse() * PH.transpose();
  EXPECT_LT((s.discrete.P_posterior - post).norm(), 1e-14 * P.norm());
  ExpectPosteriorBelowPrior(s.discrete);
  EXPECT_EQ(s.discrete.P_prior(0, 1), s.discrete.P_prior(1, 0));
}

TEST(FilterSteadyState, StableUnmeasuredStateIsFine) {
  // A measured random walk and an unmeasured first-order Gauss-Markov process: detectable, the
  // Gauss-Markov variance stays q tau / 2 and uncorrelated.
  const double q0 = 0.04, q1 = 0.3, tau = 20.0, sigma = 1.5, dt = 1.0;
  Matrix F = Matrix::Zero(2, 2);
  F(1, 1) = -1.0 / tau;
  Matrix Qc = Matrix::Zero(2, 2);
  Qc(0, 0) = q0;
  Qc(1, 1) = q1;
  const LinearModel model = Model(F, Matrix::Identity(2, 2), Qc);
  const FilterSteadyStateSummary s = FilterSteadyState(
      model, EquationKind::kContinuous, Measure(model, "m.x0", sigma), Dt(dt));
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  const Matrix& P = s.continuous.P_prior;
  EXPECT_NEAR(P(0, 0) / std::sqrt(q0 * sigma * sigma * dt), 1.0, 1e-13);
  EXPECT_NEAR(P(1, 1) / (q1 * tau / 2), 1.0, 1e-13);
  EXPECT_LT(std::abs(P(0, 1)), 1e-13 * P.norm());
  EXPECT_NEAR(s.discrete.P_prior(1, 1) / (q1 * tau / 2), 1.0, 1e-13);  // unchanged by updates
}

TEST(FilterSteadyState, NoMeasurementsGiveTheUnaidedSteadyState) {
  // p = 0: the Riccati equations reduce to Lyapunov/Stein; a Gauss-Markov process keeps
  // q tau / 2 (continuous) and Q_d / (1 - phi^2) = q tau / 2 as well (discrete).
  const double q = 0.3, tau = 20.0, dt = 1.0;
  const LinearModel model = Model(M1(-1.0 / tau), M1(1.0), M1(q));
  const FilterSteadyStateSummary s =
      FilterSteadyState(model, EquationKind::kContinuous, MakeMeasurementSet(model, {}), Dt(dt));
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_NEAR(s.continuous.P_prior(0, 0) / (q * tau / 2), 1.0, 1e-13);
  EXPECT_NEAR(s.discrete.P_prior(0, 0) / (q * tau / 2), 1.0, 1e-13);
  EXPECT_EQ(s.discrete.P_posterior(0, 0), s.discrete.P_prior(0, 0));
}

// ---------------------------------------------------------------- no steady state

TEST(FilterSteadyState, UnmeasuredRandomWalkIsNamedAndTheRestSolved) {
  const double q0 = 0.04, q1 = 0.01, sigma = 2.0, dt = 0.5;
  Matrix Qc = Matrix::Zero(2, 2);
  Qc(0, 0) = q0;
  Qc(1, 1) = q1;
  const LinearModel model = Model(Matrix::Zero(2, 2), Matrix::Identity(2, 2), Qc);
  const FilterSteadyStateSummary s = FilterSteadyState(
      model, EquationKind::kContinuous, Measure(model, "m.x0", sigma), Dt(dt));
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  EXPECT_FALSE(s.complete());
  EXPECT_NE(s.message.find("m.x1"), std::string::npos) << s.message;
  EXPECT_EQ(s.message.find("m.x0"), std::string::npos) << s.message;
  for (const FilterSteadyStateResult* r : {&s.continuous, &s.discrete}) {
    EXPECT_EQ(r->status, Status::kNoUniqueSolution);
    EXPECT_EQ(r->unsteady_states, std::vector<int>{1});
    EXPECT_EQ(r->steady_states, std::vector<int>{0});
    ASSERT_EQ(r->P_prior.rows(), 1);
  }
  // The measured walk alone: the closed forms of the scalar case.
  EXPECT_NEAR(s.continuous.P_prior(0, 0) / std::sqrt(q0 * sigma * sigma * dt), 1.0, 1e-14);
  const double qd = q0 * dt, r = sigma * sigma;
  EXPECT_NEAR(s.discrete.P_prior(0, 0) / (0.5 * (qd + std::sqrt(qd * qd + 4 * qd * r))), 1.0,
              1e-14);
}

TEST(FilterSteadyState, UnmeasuredRampNamesBothStates) {
  // A measured random walk beside an unmeasured ramp (position driven by its velocity): both
  // ramp states grow without bound.
  Matrix F = Matrix::Zero(3, 3);
  F(1, 2) = 1.0;
  Matrix G = Matrix::Zero(3, 2);
  G(0, 0) = 1.0;
  G(2, 1) = 1.0;
  const LinearModel model = Model(F, G, Matrix::Identity(2, 2) * 0.01);
  const FilterSteadyStateSummary s = FilterSteadyState(
      model, EquationKind::kContinuous, Measure(model, "m.x0", 1.0), Dt(1.0));
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  EXPECT_EQ(s.continuous.unsteady_states, (std::vector<int>{1, 2}));
  EXPECT_EQ(s.discrete.unsteady_states, (std::vector<int>{1, 2}));
  EXPECT_NE(s.message.find("m.x1, m.x2"), std::string::npos) << s.message;
}

TEST(FilterSteadyState, WalkAndConstantSeenOnlyTogetherAreBothNamed) {
  // z = x0 + x1, x0 a random walk, x1 a constant without noise: x0 - x1 is not observable and
  // grows with x0's noise, so neither state has a steady state.
  Matrix Qc = Matrix::Zero(2, 2);
  Qc(0, 0) = 0.04;
  const LinearModel model = Model(Matrix::Zero(2, 2), Matrix::Identity(2, 2), Qc);
  const MeasurementSet m = MakeMeasurementSet(model, {{"z", {{"m.x0", 1.0}, {"m.x1", 1.0}}, 1.0}});
  EXPECT_EQ(m.H, (Matrix(1, 2) << 1.0, 1.0).finished());
  const FilterSteadyStateSummary s =
      FilterSteadyState(model, EquationKind::kContinuous, m, Dt(1.0));
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  for (const FilterSteadyStateResult* r : {&s.continuous, &s.discrete}) {
    EXPECT_EQ(r->unsteady_states, (std::vector<int>{0, 1}));
    EXPECT_TRUE(r->steady_states.empty());
    EXPECT_EQ(r->P_prior.size(), 0);
    EXPECT_FALSE(r->riccati.modes.empty());
  }
  EXPECT_NE(s.message.find("2 of 2 states"), std::string::npos) << s.message;
}

TEST(FilterSteadyState, MeasuredRandomConstantWithoutNoiseIsNamed) {
  // z1 = x0 (a random walk), z2 = x1 (a constant without noise): x1's variance only decays like
  // 1/t, with no stabilizing solution; x0 and its own measurement are solved alone.
  const double q = 0.04, sigma = 2.0, dt = 0.5;
  Matrix Qc = Matrix::Zero(2, 2);
  Qc(0, 0) = q;
  const LinearModel model = Model(Matrix::Zero(2, 2), Matrix::Identity(2, 2), Qc);
  const MeasurementSet m =
      MakeMeasurementSet(model, {{"z1", {{"m.x0", 1.0}}, sigma}, {"z2", {{"m.x1", 1.0}}, 1.0}});
  const FilterSteadyStateSummary s =
      FilterSteadyState(model, EquationKind::kContinuous, m, Dt(dt));
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  for (const FilterSteadyStateResult* r : {&s.continuous, &s.discrete}) {
    EXPECT_EQ(r->unsteady_states, std::vector<int>{1});
    EXPECT_EQ(r->steady_states, std::vector<int>{0});
    ASSERT_EQ(r->P_prior.rows(), 1);
  }
  EXPECT_NEAR(s.continuous.P_prior(0, 0) / std::sqrt(q * sigma * sigma * dt), 1.0, 1e-14);
  EXPECT_NE(s.message.find("1 of 2 states have none: m.x1 (the rest was solved)"),
            std::string::npos)
      << s.message;
}

// ---------------------------------------------------------------- models and options

TEST(FilterSteadyState, ModelFileWithDefaultDtAndDiscreteModel) {
  const std::string text = R"(name: walk
dt: 0.5
blocks:
  - name: w
    type: custom
    states: [x]
    F: [[0]]
    Qc: [[0.04]]
)";
  const LoadedModel model = LoadModelString(text);
  const FilterSteadyStateSummary s = FilterSteadyState(model, Measure(model.model, "w.x", 2.0));
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.dt, 0.5);
  EXPECT_NEAR(s.continuous.P_prior(0, 0) / std::sqrt(0.04 * 4.0 * 0.5), 1.0, 1e-14);
  // The same walk as a discrete model with Q_d = q dt: only the discrete filter.
  const LinearModel d = Model(M1(1.0), M1(1.0), M1(0.02));
  const FilterSteadyStateSummary sd =
      FilterSteadyState(d, EquationKind::kDiscrete, Measure(d, "m.x0", 2.0));
  ASSERT_EQ(sd.status, Status::kSuccess) << sd.message;
  EXPECT_FALSE(sd.continuous.solved);
  EXPECT_EQ(sd.dt, 0.0);
  EXPECT_NEAR(sd.discrete.P_prior(0, 0) / s.discrete.P_prior(0, 0), 1.0, 1e-14);
  EXPECT_NE(sd.BriefReport().find("discrete success"), std::string::npos) << sd.BriefReport();
}

TEST(FilterSteadyState, OptionsValidation) {
  std::string why;
  FilterSteadyStateOptions o;
  EXPECT_TRUE(o.IsValid(&why));
  o.dt = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why.rfind("dt", 0), 0u) << why;
  o = {};
  o.dt = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(o.IsValid(nullptr));
  o = {};
  o.continuous = o.discrete = false;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.riccati.tolerance = 2.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why.rfind("riccati.tolerance", 0), 0u) << why;
  o = {};
  o.num_threads = -1;
  EXPECT_FALSE(o.IsValid(&why));
}

TEST(FilterSteadyState, BadInputThrowsInputError) {
  const LinearModel model = Model(M1(0.0), M1(1.0), M1(0.04));
  const MeasurementSet good = Measure(model, "m.x0", 1.0);
  auto run = [&](const MeasurementSet& m, const FilterSteadyStateOptions& o) {
    return FilterSteadyState(model, EquationKind::kContinuous, m, o);
  };
  EXPECT_NO_THROW(run(good, Dt(1.0)));
  MeasurementSet m = good;
  m.H = Matrix::Ones(1, 2);  // dimension mismatch
  EXPECT_THROW(run(m, Dt(1.0)), InputError);
  m = good;
  m.R = Matrix::Ones(2, 2);
  EXPECT_THROW(run(m, Dt(1.0)), InputError);
  m = good;
  m.R(0, 0) = 0.0;  // not positive definite
  EXPECT_THROW(run(m, Dt(1.0)), InputError);
  m = good;
  m.R(0, 0) = -1.0;
  EXPECT_THROW(run(m, Dt(1.0)), InputError);
  m = good;
  m.H(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(run(m, Dt(1.0)), InputError);
  m = good;
  m.R(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(run(m, Dt(1.0)), InputError);
  m = good;
  m.names = {"a", "b"};
  EXPECT_THROW(run(m, Dt(1.0)), InputError);
  EXPECT_THROW(run(good, Dt(0.0)), InputError);  // a continuous model needs dt
  FilterSteadyStateOptions both_off = Dt(1.0);
  both_off.continuous = both_off.discrete = false;
  EXPECT_THROW(run(good, both_off), InputError);
  LinearModel bad = model;
  bad.Qc(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(FilterSteadyState(bad, EquationKind::kContinuous, good, Dt(1.0)), InputError);
  // Measurement definitions.
  EXPECT_THROW(MakeMeasurementSet(model, {{"z", {{"m.nope", 1.0}}, 1.0}}), InputError);
  EXPECT_THROW(MakeMeasurementSet(model, {{"z", {{"m.x0", 1.0}}, 0.0}}), InputError);
  EXPECT_THROW(MakeMeasurementSet(model, {{"z", {{"m.x0", 1.0}}, -2.0}}), InputError);
  EXPECT_THROW(MakeMeasurementSet(model, {{"", {{"m.x0", 1.0}}, 1.0}}), InputError);
  EXPECT_THROW(MakeMeasurementSet(model, {{"z", {{"m.x0", 1.0}}, 1.0}, {"z", {}, 1.0}}),
               InputError);
  EXPECT_THROW(MakeMeasurementSet(
                   model, {{"z", {{"m.x0", std::numeric_limits<double>::infinity()}}, 1.0}}),
               InputError);
  try {
    run(m, Dt(1.0));
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
}

}  // namespace
}  // namespace covprop
