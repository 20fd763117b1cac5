// Tests of covprop::ModelSteadyState (the call behind `covprop steady`) and
// covprop::ModelOutputSpectrum (behind `covprop psd`): closed forms of Gauss-Markov processes
// (continuous and discrete), a correlated pair solved by hand, the states without a steady
// state named as kNoUniqueSolution with the stable part still solved (Example 4.8), PSDs and
// autocorrelations of Table 4.2, and InputError for bad options and unknown outputs.

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "covprop/analysis/output_spectrum.hpp"
#include "covprop/analysis/steady_state.hpp"
#include "covprop/core/error.hpp"
#include "covprop/models/model_file.hpp"
#include "test_paths.hpp"

namespace covprop {
namespace {

// dx = F x dt + G dw, E[w w'] = Qc; states "m.x0", "m.x1", ...
LinearModel Model(const Matrix& F, const Matrix& Qc) {
  LinearModel m;
  std::vector<std::string> local, noises;
  for (Eigen::Index i = 0; i < F.rows(); ++i) {
    local.push_back("x" + std::to_string(i));
    noises.push_back("m.w" + std::to_string(i));
  }
  m.states.AddBlock("m", local);
  m.F = F;
  m.G = Matrix::Identity(F.rows(), F.rows());
  m.Qc = Qc;
  m.noise_names = noises;
  m.H = Matrix(0, F.rows());
  m.R = Matrix(0, 0);
  return m;
}

Matrix M1(double v) { return Matrix::Constant(1, 1, v); }

LoadedModel Bundled(const std::string& name) {
  return LoadModelFile(std::string(COVPROP_SOURCE_DIR) + "/examples/models/" + name + ".yaml");
}

// ---------------------------------------------------------------- steady state

TEST(ModelSteadyState, GaussMarkovVarianceIsQTauOverTwo) {
  const double tau = 20.0, q = 0.3;
  const ModelSteadyStateSummary s =
      ModelSteadyState(Model(M1(-1.0 / tau), M1(q)), EquationKind::kContinuous);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_TRUE(s.complete());
  EXPECT_EQ(s.method, ModelSteadyStateMethod::kDense);
  EXPECT_EQ(s.steady_states, std::vector<int>{0});
  EXPECT_NEAR(s.P(0, 0) / (q * tau / 2), 1.0, 1e-14);
  EXPECT_NEAR(s.sigma(0) / std::sqrt(q * tau / 2), 1.0, 1e-14);
  EXPECT_LT(s.relative_residual, 1e-14);
}

TEST(ModelSteadyState, CorrelatedPairSolvedByHand) {
  // x0' = -x0 + w, x1' = x0 - 2 x1: P00 = 1/2, P01 = P00 / 3, P11 = P01 / 2.
  const Matrix F = (Matrix(2, 2) << -1, 0, 1, -2).finished();
  const Matrix Qc = (Matrix(2, 2) << 1, 0, 0, 0).finished();
  const ModelSteadyStateSummary s = ModelSteadyState(Model(F, Qc), EquationKind::kContinuous);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_NEAR(s.P(0, 0), 0.5, 1e-15);
  EXPECT_NEAR(s.P(0, 1), 1.0 / 6, 1e-15);
  EXPECT_NEAR(s.P(1, 1), 1.0 / 12, 1e-15);
  ASSERT_EQ(s.correlations.size(), 1u);
  EXPECT_EQ(s.correlations[0].a, 0);
  EXPECT_EQ(s.correlations[0].b, 1);
  EXPECT_NEAR(s.correlations[0].rho, std::sqrt(24.0) / 6, 1e-14);
  ModelSteadyStateOptions none;
  none.top_correlations = 0;
  EXPECT_TRUE(ModelSteadyState(Model(F, Qc), EquationKind::kContinuous, none).correlations.empty());
}

TEST(ModelSteadyState, StatesWithoutASteadyStateAreNamedAndTheStablePartSolved) {
  // A random walk (x0) beside a Gauss-Markov state (x1): only x1 has a steady state.
  const Matrix F = (Matrix(2, 2) << 0, 0, 0, -0.5).finished();
  const Matrix Qc = (Matrix(2, 2) << 1, 0, 0, 0.8).finished();
  const ModelSteadyStateSummary s = ModelSteadyState(Model(F, Qc), EquationKind::kContinuous);
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  EXPECT_FALSE(s.complete());
  EXPECT_EQ(s.method, ModelSteadyStateMethod::kPartial);
  EXPECT_EQ(s.unsteady_states, std::vector<int>{0});
  EXPECT_EQ(s.steady_states, std::vector<int>{1});
  ASSERT_EQ(s.P.rows(), 1);
  EXPECT_NEAR(s.P(0, 0), 0.8, 1e-14);  // q tau / 2 with tau = 2
  EXPECT_EQ(s.message,
            "no steady state: 1 of 2 states have none: m.x0 (the stable part was solved)");
}

TEST(ModelSteadyState, Example48DiscreteFromTheModelFile) {
  // x1 (eigenvalue -1) has no steady state; P22 = 1 (docs/references.md#corrections).
  const ModelSteadyStateSummary s = ModelSteadyState(Bundled("example48"));
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  EXPECT_EQ(s.kind, EquationKind::kDiscrete);
  EXPECT_NE(s.message.find("ex.x1"), std::string::npos) << s.message;
  EXPECT_EQ(s.message.find("ex.x2"), std::string::npos) << s.message;
  ASSERT_EQ(s.P.rows(), 1);
  EXPECT_NEAR(s.P(0, 0), 1.0, 1e-14);
}

TEST(ModelSteadyState, DiscreteAr1AndEmptyModel) {
  // x_{k+1} = a x_k + w: P = q / (1 - a^2).
  const ModelSteadyStateSummary s =
      ModelSteadyState(Model(M1(0.8), M1(0.36)), EquationKind::kDiscrete);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_NEAR(s.P(0, 0), 1.0, 1e-14);
  const ModelSteadyStateSummary e = ModelSteadyState(Bundled("white_noise"));
  EXPECT_EQ(e.status, Status::kSuccess);
  EXPECT_EQ(e.method, ModelSteadyStateMethod::kNone);
  EXPECT_EQ(e.P.size(), 0);
}

TEST(ModelSteadyState, StrongestCorrelationsOrderAndThreshold) {
  const Matrix P = (Matrix(3, 3) << 1, 0.5, -0.9, 0.5, 1, 1e-14, -0.9, 1e-14, 1).finished();
  const std::vector<StateCorrelation> c = StrongestCorrelations(P, 5);
  ASSERT_EQ(c.size(), 2u);  // |rho| = 1e-14 is below the threshold
  EXPECT_EQ(c[0].a, 0);
  EXPECT_EQ(c[0].b, 2);
  EXPECT_EQ(c[0].rho, -0.9);
  EXPECT_EQ(c[1].rho, 0.5);
  EXPECT_EQ(StrongestCorrelations(P, 1).size(), 1u);
}

TEST(ModelSteadyState, BadOptionsAndNames) {
  ModelSteadyStateOptions o;
  o.top_correlations = -1;
  EXPECT_THROW(ModelSteadyState(Model(M1(-1), M1(1)), EquationKind::kContinuous, o), InputError);
  o.top_correlations = 1;
  o.num_threads = -1;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("num_threads"), std::string::npos);
  for (auto m : {ModelSteadyStateMethod::kNone, ModelSteadyStateMethod::kPartial,
                 ModelSteadyStateMethod::kDense}) {
    ModelSteadyStateMethod back = ModelSteadyStateMethod::kNone;
    ASSERT_TRUE(FromString(ToString(m), &back));
    EXPECT_EQ(back, m);
  }
  ModelSteadyStateMethod m = ModelSteadyStateMethod::kDense;
  EXPECT_FALSE(FromString("partial", &m));
  EXPECT_EQ(m, ModelSteadyStateMethod::kDense);
}

// ---------------------------------------------------------------- output spectrum

TEST(ModelOutputSpectrum, FirstOrderGaussMarkovTable42) {
  // PSD 2 sigma^2 beta / (w^2 + beta^2), autocorrelation sigma^2 e^{-beta tau}.
  const double sigma2 = 2.5, beta = 0.4;
  OutputSpectrumOptions o;
  o.points = 40;
  const OutputSpectrumSummary s = ModelOutputSpectrum(
      Model(M1(-beta), M1(2 * sigma2 * beta)), EquationKind::kContinuous, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(s.output, "m.x0");  // no outputs: the first state
  EXPECT_TRUE(s.steady_state);
  EXPECT_NEAR(s.variance / sigma2, 1.0, 1e-14);
  EXPECT_NEAR(s.omega_min, 0.01 * beta, 1e-17);  // the default grid from F's eigenvalue
  EXPECT_NEAR(s.omega_max, 100 * beta, 1e-13);
  ASSERT_EQ(s.omega.size(), 40u);
  ASSERT_EQ(s.tau.size(), 40u);
  for (size_t k = 0; k < s.omega.size(); ++k) {
    const double w = s.omega[k];
    EXPECT_NEAR(s.psd[k] / (2 * sigma2 * beta / (w * w + beta * beta)), 1.0, 1e-12) << w;
    EXPECT_NEAR(s.autocorrelation[k], sigma2 * std::exp(-beta * s.tau[k]), 1e-12) << s.tau[k];
  }
  EXPECT_NEAR(s.tau.back(), 5.0 / beta, 1e-12);  // default: 5 / decay rate
}

TEST(ModelOutputSpectrum, OutputRowAndWhiteNoise) {
  // z = 3 x + v, E[v v'] = r: Psi = 9 Psi_x + r.
  LinearModel m = Model(M1(-1.0), M1(2.0));
  m.H = M1(3.0);
  m.R = M1(0.7);
  m.output_names = {"z"};
  OutputSpectrumOptions o;
  o.omega_min = 0.1;
  o.omega_max = 10;
  o.points = 11;
  const OutputSpectrumSummary s = ModelOutputSpectrum(m, EquationKind::kContinuous, o);
  EXPECT_EQ(s.output, "z");
  EXPECT_EQ(s.white_noise_psd, 0.7);
  EXPECT_EQ(s.omega.front(), 0.1);
  EXPECT_NEAR(s.omega.back(), 10.0, 1e-13);
  for (size_t k = 0; k < s.omega.size(); ++k) {
    const double w = s.omega[k];
    EXPECT_NEAR(s.psd[k] / (9 * 2.0 / (w * w + 1) + 0.7), 1.0, 1e-12) << w;
  }
  EXPECT_NEAR(s.variance, 9 * 1.0, 1e-13);  // 9 q / (2 beta), without the white noise
  o.output = "m.x0";  // a state by name
  EXPECT_NEAR(ModelOutputSpectrum(m, EquationKind::kContinuous, o).variance, 1.0, 1e-14);
}

TEST(ModelOutputSpectrum, DiscreteAr1) {
  // Psi(w) = q / |e^{jw} - a|^2, psi(k) = a^k q / (1 - a^2) at integer lags.
  const double a = 0.6, q = 0.5;
  OutputSpectrumOptions o;
  o.points = 30;
  o.tau_max = 29;
  const OutputSpectrumSummary s =
      ModelOutputSpectrum(Model(M1(a), M1(q)), EquationKind::kDiscrete, o);
  ASSERT_TRUE(s.steady_state);
  EXPECT_NEAR(s.omega_max, M_PI, 1e-15);
  for (size_t k = 0; k < s.omega.size(); ++k) {
    const double w = s.omega[k];
    EXPECT_NEAR(s.psd[k] / (q / (1 - 2 * a * std::cos(w) + a * a)), 1.0, 1e-12) << w;
    EXPECT_EQ(s.tau[k], static_cast<double>(k));
    EXPECT_NEAR(s.autocorrelation[k] / (std::pow(a, static_cast<double>(k)) * q / (1 - a * a)),
                1.0, 1e-12);
  }
}

TEST(ModelOutputSpectrum, RandomWalkHasNoAutocorrelation) {
  const OutputSpectrumSummary s =
      ModelOutputSpectrum(Model(M1(0.0), M1(2.0)), EquationKind::kContinuous);
  EXPECT_EQ(s.status, Status::kSuccess);
  EXPECT_FALSE(s.steady_state);
  EXPECT_TRUE(std::isnan(s.variance));
  EXPECT_TRUE(s.tau.empty());
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("no steady state"), std::string::npos);
  for (size_t k = 0; k < s.omega.size(); ++k)
    EXPECT_NEAR(s.psd[k] * s.omega[k] * s.omega[k] / 2.0, 1.0, 1e-12);  // q / w^2
}

TEST(ModelOutputSpectrum, ModelFileUnitsAndBadInput) {
  const OutputSpectrumSummary s = ModelOutputSpectrum(Bundled("gm_sensor_bank"));
  EXPECT_FALSE(s.output.empty());
  EXPECT_FALSE(s.units.empty());
  const LinearModel m = Model(M1(-1), M1(1));
  using Edit = void (*)(OutputSpectrumOptions*);
  const std::vector<Edit> edits = {
      [](OutputSpectrumOptions* o) { o->points = 1; },
      [](OutputSpectrumOptions* o) { o->omega_min = -1; },
      [](OutputSpectrumOptions* o) { o->tau_max = std::nan(""); },
      [](OutputSpectrumOptions* o) { o->omega_min = 5, o->omega_max = 1; },
      [](OutputSpectrumOptions* o) { o->output = "nothing"; }};
  for (Edit bad : edits) {
    OutputSpectrumOptions o;
    bad(&o);
    EXPECT_THROW(ModelOutputSpectrum(m, EquationKind::kContinuous, o), InputError);
  }
  try {
    OutputSpectrumOptions o;
    o.output = "nothing";
    ModelOutputSpectrum(Bundled("gm_sensor_bank"), o);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'nothing' (outputs: "), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace covprop
