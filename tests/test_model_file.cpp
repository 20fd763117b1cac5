// YAML model files: every bundled model against the library builders called directly, every
// validation error path (message names file, line and key), seed Examples 4.8 and 4.9 through
// a model file (closed forms of docs/references.md#corrections).

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/models/augmentation.hpp"
#include "covprop/models/imu_error_models.hpp"
#include "covprop/models/ins_error_model.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/models/shaping_filters.hpp"
#include "covprop/solvers/block_triangular.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "test_paths.hpp"

namespace covprop {
namespace {

const double kPi = 3.14159265358979323846;
const double kG = 9.80665;

std::string ModelPath(const std::string& name) {
  return std::string(COVPROP_SOURCE_DIR) + "/examples/models/" + name + ".yaml";
}

double RelDiff(const Matrix& a, const Matrix& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return INFINITY;
  const double nb = b.norm();
  return nb == 0.0 ? a.norm() : (a - b).norm() / nb;
}

void ExpectSameModel(const LoadedModel& got, const LinearModel& ref, const Matrix& P0,
                     double tol = 1e-14) {
  EXPECT_EQ(got.model.states.names(), ref.states.names());
  EXPECT_LE(RelDiff(got.model.F, ref.F), tol);
  // Noise order may differ between composition routes; the process noise G Qc G' may not.
  EXPECT_LE(RelDiff(got.model.G * got.model.Qc * got.model.G.transpose(),
                    ref.G * ref.Qc * ref.G.transpose()),
            tol);
  EXPECT_LE(RelDiff(got.P0, P0), tol);
}

// ---------------------------------------------------------------------------------------------
// Bundled models against the builders

TEST(ModelFile, Ins69MatchesTheLibraryBuilder) {
  const LoadedModel m = LoadModelFile(ModelPath("ins69"));
  ASSERT_EQ(m.num_states(), 69);
  EXPECT_EQ(m.model.states.name(0), "nav.r.N");
  EXPECT_EQ(m.model.states.name(9), "accel.b_A.x");
  EXPECT_EQ(m.model.states.name(21), "gyro.b_g.x");
  EXPECT_EQ(m.blocks.size(), 3u);
  EXPECT_EQ(m.blocks[1].type, "accelerometer");
  EXPECT_EQ(m.blocks[2].offset, 21);
  EXPECT_EQ(m.blocks[2].size, 48);
  InsOperatingPoint op;
  op.latitude = 45.0 * kPi / 180.0;
  InsModelOptions opt;
  opt.sigma0_position = Eigen::Vector3d(1.0, 1.0, 2.0);
  opt.sigma0_velocity = Eigen::Vector3d(0.01, 0.01, 0.02);
  opt.sigma0_attitude = Eigen::Vector3d(0.01, 0.01, 0.1) * kPi / 180.0;
  const ErrorModel ref =
      BuildInsErrorModel(op, TacticalGradeAccelConfig(), TacticalGradeGyroConfig(), opt);
  ExpectSameModel(m, ref.model, ref.P0, 1e-13);
  EXPECT_EQ(m.model.num_outputs(), 0);  // sensor outputs are dropped once they drive the nav
  EXPECT_EQ(m.state_units[0], "m");
  EXPECT_EQ(m.state_units[9], "m/s^2");
  ASSERT_TRUE(m.default_dt.has_value());
  EXPECT_EQ(*m.default_dt, 1.0);
}

TEST(ModelFile, ImuArrayMatchesTheLibraryBuilder) {
  const LoadedModel m = LoadModelFile(ModelPath("imu_array"));
  ASSERT_EQ(m.num_states(), 9 + 10 * 60);
  InsOperatingPoint op;
  op.latitude = 45.0 * kPi / 180.0;
  std::vector<ImuErrorConfig> imus(10);
  for (ImuErrorConfig& c : imus) {
    c.accel = TacticalGradeAccelConfig();
    c.gyro = TacticalGradeGyroConfig();
  }
  const ErrorModel ref = BuildInsErrorModel(op, imus);
  ExpectSameModel(m, ref.model, ref.P0, 1e-13);
}

struct FilterCase {
  std::string file;
  std::string type;
  ShapingParameters params;
  ShapingListParameters lists;
};

TEST(ModelFile, EveryShapingFilterModelMatchesTheFactory) {
  const double g = kG;
  const std::vector<FilterCase> cases = {
      {"white_noise", "white_noise", {{"q", std::pow(0.1 * kPi / 180 / 60, 2)}}, {}},
      {"random_constant", "random_constant", {{"sigma", kPi / 180 / 3600}}, {}},
      {"random_walk", "random_walk",
       {{"q", std::pow(0.01 * kPi / 180 / 3600 / 60, 2)}, {"sigma0", 0.1 * kPi / 180 / 3600}},
       {}},
      {"random_ramp", "random_ramp", {{"q", 1e-6}, {"sigma0", 1.0}, {"sigma_rate0", 0.01}}, {}},
      {"triple_integrator", "triple_integrator",
       {{"q", 0.01}, {"sigma0", 10.0}, {"sigma_rate0", 1.0}, {"sigma_accel0", 0.1}}, {}},
      {"gauss_markov", "gauss_markov", {{"sigma", 50e-6 * g}, {"tau", 300.0}}, {}},
      {"first_order_gauss_markov", "first_order_gauss_markov", {{"sigma", 1.0}, {"tau", 1.0}},
       {}},
      {"second_order_gauss_markov", "second_order_gauss_markov",
       {{"omega_n", 0.2 * kPi}, {"zeta", 0.7071067811865476}, {"sigma", 0.5}}, {}},
      {"damped_oscillator", "damped_oscillator", {{"omega_r", 2.0}, {"tau_d", 5.0}, {"q", 0.3}},
       {}},
      {"sinusoid", "sinusoid", {{"sigma", 0.01}, {"omega0", 2 * kPi}}, {}},
  };
  for (const FilterCase& c : cases) {
    SCOPED_TRACE(c.file);
    const LoadedModel m = LoadModelFile(ModelPath(c.file));
    const ShapingFilter f = MakeShapingFilter(c.type, c.params, c.lists);
    const LinearModel ref = ToLinearModel(f, m.blocks.at(0).name);
    ExpectSameModel(m, ref, InitialCovariance(f), 1e-14);
    EXPECT_LE(RelDiff(m.model.H, ref.H), 1e-15);
    EXPECT_LE(RelDiff(m.model.R, ref.R), 1e-14);
    EXPECT_EQ(m.model.output_names, ref.output_names);
  }
  for (const std::string axis : {"longitudinal", "vertical", "lateral", "vertical_first_order",
                                  "lateral_first_order"}) {
    SCOPED_TRACE(axis);
    const LoadedModel m = LoadModelFile(ModelPath("dryden_" + axis));
    const ShapingFilter f = MakeShapingFilter(
        "dryden_" + axis, {{"sigma", 1.5}, {"length_scale", 533.0}, {"airspeed", 50.0}});
    const LinearModel ref = ToLinearModel(f, "gust");
    ExpectSameModel(m, ref, InitialCovariance(f), 1e-15);
  }
}

TEST(ModelFile, ArModelIsTheCompanionForm) {
  const LoadedModel m = LoadModelFile(ModelPath("ar"));
  EXPECT_TRUE(m.discrete);
  Matrix Phi(2, 2);
  Phi << 1.5, -0.7, 1.0, 0.0;
  EXPECT_EQ(m.model.F, Phi);
  Matrix Q = m.model.G * m.model.Qc * m.model.G.transpose();
  Matrix Qref = Matrix::Zero(2, 2);
  Qref(0, 0) = 1.0;
  EXPECT_EQ(Q, Qref);
}

TEST(ModelFile, GnssClockMatchesTheBuilder) {
  const LoadedModel m = LoadModelFile(ModelPath("gnss_clock"));
  const ErrorModel ref =
      BuildGnssClockModel(GnssClockConfig::FromAllan(2e-19, 2e-20, 100.0, 1.0), "clock");
  ExpectSameModel(m, ref.model, ref.P0, 1e-15);
  EXPECT_EQ(m.model.output_names, ref.model.output_names);
}

TEST(ModelFile, CustomBlockTakesTheMatricesAsWritten) {
  const LoadedModel m = LoadModelFile(ModelPath("custom_resonator"));
  Matrix F(2, 2);
  F << 0.0, 1.0, -4.04, -0.4;
  EXPECT_EQ(m.model.F, F);
  EXPECT_EQ(m.model.G, (Matrix(2, 1) << 0.0, 1.0).finished());
  EXPECT_EQ(m.model.Qc(0, 0), 0.3);
  EXPECT_EQ(m.model.H, (Matrix(1, 2) << 1.0, 0.0).finished());
  EXPECT_EQ(m.model.R(0, 0), 0.01);
  EXPECT_EQ(m.model.output_names, std::vector<std::string>{"osc.pos_meas"});
  EXPECT_EQ(m.model.noise_names, std::vector<std::string>{"osc.accel"});
  EXPECT_EQ(m.P0, (Matrix(2, 2) << 1.0, 0.0, 0.0, 0.25).finished());
  EXPECT_EQ(m.state_units, (std::vector<std::string>{"m", "m/s"}));
}

TEST(ModelFile, SensorBankCouplingAndColouredMeasurementNoise) {
  const LoadedModel m = LoadModelFile(ModelPath("gm_sensor_bank"));
  const auto& s = m.model.states;
  const Eigen::Index bx = s.IndexOf("bias_x.x"), by = s.IndexOf("bias_y.x");
  EXPECT_EQ(m.model.F(by, bx), 0.005);   // coupling (eq. 4.81)
  EXPECT_EQ(m.model.F(by, by), -1.0 / 60.0);
  EXPECT_EQ(m.model.F(s.IndexOf("bias_z.x"), s.IndexOf("bias_z.x")), -1.0 / 300.0);
  // Output accel_y = bias_y + vibration.y (eq. 4.87), white part 1e-8.
  const auto& outs = m.model.output_names;
  const Eigen::Index k = std::find(outs.begin(), outs.end(), "accel_y") - outs.begin();
  ASSERT_LT(k, m.model.num_outputs());
  const Eigen::Index vib = std::find(outs.begin(), outs.end(), "vibration.y") - outs.begin();
  Vector expected = m.model.H.row(vib).transpose();
  expected(by) += 1.0;
  EXPECT_EQ(Vector(m.model.H.row(k).transpose()), expected);
  EXPECT_EQ(m.model.R(k, k), 1e-8 + m.model.R(vib, vib));
  EXPECT_EQ(m.output_units[static_cast<size_t>(k)], "m/s^2");
  EXPECT_EQ(*m.default_duration, 600.0);
}

TEST(ModelFile, UnitSuffixesConvertToSI) {
  const LoadedModel m = LoadModelString(R"(
name: u
blocks:
  - {name: a, type: gauss_markov, sigma_mg: 2.0, tau_min: 3.0}
  - {name: b, type: gauss_markov, sigma_deg_per_h: 1.0, tau_h: 1.0}
  - {name: c, type: random_walk, q_deg_per_sqrt_h: 0.3}
  - {name: d, type: random_walk, q_ug_per_sqrt_hz: 20.0}
)");
  EXPECT_NEAR(m.P0(0, 0), std::pow(2e-3 * kG, 2), 1e-20);
  EXPECT_DOUBLE_EQ(m.model.F(0, 0), -1.0 / 180.0);
  EXPECT_NEAR(m.P0(1, 1), std::pow(kPi / 180 / 3600, 2), 1e-25);
  EXPECT_DOUBLE_EQ(m.model.F(1, 1), -1.0 / 3600.0);
  EXPECT_DOUBLE_EQ(m.model.Qc(2, 2), std::pow(0.3 * kPi / 180 / 60, 2));
  EXPECT_DOUBLE_EQ(m.model.Qc(3, 3), std::pow(20e-6 * kG, 2));
}

TEST(ModelFile, ParameterGroupsOfSensorBlocks) {
  const LoadedModel m = LoadModelString(R"(
name: s
blocks:
  - name: acc
    type: accelerometer
    bias: {process: gauss_markov, sigma_ug: 30, tau: 100}
    scale_factor: {process: random_walk, q: 1.0e-12, sigma0_ppm: 50}
)");
  ASSERT_EQ(m.num_states(), 12);
  AccelErrorConfig c;
  c.bias = ParameterProcess::GaussMarkov(30e-6 * kG, 100.0);
  c.scale_factor = ParameterProcess::RandomWalk(50e-6, 1e-12);
  const ErrorModel ref = BuildAccelErrorModel(c, Eigen::Vector3d(0, 0, -kG), "acc");
  ExpectSameModel(m, ref.model, ref.P0, 1e-14);
}

// ---------------------------------------------------------------------------------------------
// Seed examples through a model file

TEST(ModelFile, Example48PartialSteadyStateThroughTheModelFile) {
  const LoadedModel m = LoadModelFile(ModelPath("example48"));
  ASSERT_TRUE(m.discrete);
  const Matrix Q = m.model.G * m.model.Qc * m.model.G.transpose();
  const PartialSteadyStateSummary r = PartialSteadyState(EquationKind::kDiscrete, m.model.F, Q);
  ASSERT_EQ(r.status, Status::kSuccess);
  ASSERT_EQ(r.unsteady_states, std::vector<int>{0});
  EXPECT_EQ(m.model.states.name(0), "ex.x1");
  const double e1 = std::exp(-1.0);
  EXPECT_NEAR(r.P(1, 1), 1.0, 1e-14);                 // P22 = 1 (docs/references.md#corrections)
  EXPECT_NEAR(r.P(0, 1), e1 / (1.0 + e1), 1e-14);     // P12 = e^-1 / (1 + e^-1)
}

TEST(ModelFile, Example49SteadyStateThroughTheModelFile) {
  for (const std::string file : {"damped_oscillator", "custom_resonator"}) {
    SCOPED_TRACE(file);
    const LoadedModel m = LoadModelFile(ModelPath(file));
    const Matrix Q = m.model.G * m.model.Qc * m.model.G.transpose();
    Matrix P;
    const LyapunovSummary s = SolveLyapunov(EquationKind::kContinuous, m.model.F, Q, &P);
    ASSERT_EQ(s.status, Status::kSuccess);
    const double wr = 2.0, td = 5.0, q = 0.3, w2 = wr * wr + 1.0 / (td * td);
    Matrix ref = Matrix::Zero(2, 2);
    ref(0, 0) = q * td / (4.0 * w2);
    ref(1, 1) = q * td / (4.0 * w2) * w2;
    EXPECT_LE(RelDiff(P, ref), 1e-14);
  }
}

// ---------------------------------------------------------------------------------------------
// Validation: every error path names the file, the line and the key.

struct BadCase {
  std::string what;
  std::string yaml;
  long line;
  std::string key;
  std::string problem;  // a fragment of the message
};

TEST(ModelFile, EveryValidationErrorNamesFileLineAndKey) {
  const std::string head = "name: bad\nblocks:\n";  // blocks start on line 3
  const std::vector<BadCase> cases = {
      {"syntax", "name: bad\nblocks: [\n  - {name: a\n", 0, "", "YAML syntax error"},
      {"unknown top key", "name: bad\ncolour: red\nblocks:\n  - {name: a, type: random_constant, sigma: 1}\n",
       2, "colour", "unknown key"},
      {"unknown block key", head + "  - name: a\n    type: gauss_markov\n    sigma: 1\n    tau: 2\n    colour: 3\n",
       7, "a.colour", "unknown key"},
      {"missing name", "blocks:\n  - {name: a, type: random_constant, sigma: 1}\n", 1, "name",
       "missing"},
      {"missing blocks", "name: bad\n", 1, "blocks", "missing"},
      {"missing field", head + "  - name: a\n    type: gauss_markov\n    sigma: 1\n", 3, "a.tau",
       "missing"},
      {"missing type", head + "  - name: a\n    sigma: 1\n", 3, "a.type", "missing"},
      {"negative variance", head + "  - name: a\n    type: random_walk\n    q: -1\n", 5, "a.q",
       ">= 0"},
      {"negative sigma", head + "  - name: a\n    type: gauss_markov\n    sigma: -2\n    tau: 1\n",
       5, "a.sigma", ">= 0"},
      {"zero correlation time", head + "  - name: a\n    type: gauss_markov\n    sigma: 1\n    tau: 0\n",
       6, "a.tau", "> 0"},
      {"negative correlation time (unit)",
       head + "  - name: a\n    type: gauss_markov\n    sigma: 1\n    tau_min: -3\n", 6,
       "a.tau_min", "> 0"},
      {"unknown type", head + "  - name: a\n    type: pink_noise\n", 4, "a.type",
       "unknown block type 'pink_noise'"},
      {"duplicate block", head + "  - {name: a, type: random_constant, sigma: 1}\n  - {name: a, type: random_constant, sigma: 1}\n",
       4, "name", "named twice"},
      {"duplicate key", head + "  - name: a\n    type: gauss_markov\n    sigma: 1\n    sigma: 2\n    tau: 1\n",
       6, "].sigma", "given twice"},
      {"two spellings", head + "  - name: a\n    type: gauss_markov\n    sigma: 1\n    sigma_mg: 2\n    tau: 1\n",
       6, "sigma_mg", "second time"},
      {"non-finite", head + "  - name: a\n    type: gauss_markov\n    sigma: .nan\n    tau: 1\n", 5,
       "a.sigma", "non-finite"},
      {"infinite", head + "  - name: a\n    type: gauss_markov\n    sigma: 1\n    tau: .inf\n", 6,
       "a.tau", "non-finite"},
      {"overflow", head + "  - name: a\n    type: gauss_markov\n    sigma: 1e999\n    tau: 1\n", 5,
       "a.sigma", "non-finite"},
      {"not a number", head + "  - name: a\n    type: gauss_markov\n    sigma: big\n    tau: 1\n",
       5, "a.sigma", "expected a number"},
      {"wrong type list", head + "  - name: a\n    type: gauss_markov\n    sigma: [1, 2]\n    tau: 1\n",
       5, "a.sigma", "expected a number"},
      {"blocks not a list", "name: bad\nblocks: 3\n", 2, "blocks", "expected a list"},
      {"block not a mapping", head + "  - 3\n", 3, "blocks[1]", "expected a mapping"},
      {"custom F clash", head + "  - name: c\n    type: custom\n    states: [p, v]\n    F: [[0, 1]]\n",
       6, "c.F", "needs 2 x 2"},
      {"custom ragged", head + "  - name: c\n    type: custom\n    states: [p, v]\n    F: [[0, 1], [2]]\n",
       6, "c.F", "row 2 has 1 entries"},
      {"custom G rows", head + "  - name: c\n    type: custom\n    states: [p]\n    F: [[0]]\n    G: [[1], [2]]\n",
       7, "c.G", "rows"},
      {"custom Qc clash", head + "  - name: c\n    type: custom\n    states: [p]\n    F: [[-1]]\n    Qc: [[1, 0], [0, 1]]\n",
       7, "c.Qc", "needs 1 x 1"},
      {"custom negative Qc", head + "  - name: c\n    type: custom\n    states: [p]\n    F: [[-1]]\n    Qc: [[-1]]\n",
       7, "c.Qc", "negative variance"},
      {"custom asymmetric Qc", head + "  - name: c\n    type: custom\n    states: [p, v]\n    F: [[-1, 0], [0, -1]]\n    Qc: [[1, 0.5], [0, 1]]\n",
       7, "c.Qc", "not symmetric"},
      {"custom H columns", head + "  - name: c\n    type: custom\n    states: [p]\n    F: [[-1]]\n    H: [[1, 2]]\n",
       7, "c.H", "columns"},
      {"custom duplicate state", head + "  - name: c\n    type: custom\n    states: [p, p]\n    F: [[-1, 0], [0, -1]]\n",
       3, "name", "p"},
      {"coupling unknown state", head + "  - {name: a, type: gauss_markov, sigma: 1, tau: 1}\ncouplings:\n  - {from: a.x, to: b.x, gain: 1}\n",
       5, "couplings[1].to", "no state named 'b.x'"},
      {"coupling block size", head + "  - {name: a, type: gauss_markov, sigma: 1, tau: 1}\n  - {name: b, type: gauss_markov, sigma: 1, tau: 1}\ncouplings:\n  - from: a\n    to: b\n    F: [[1, 2]]\n",
       8, "couplings[1].F", "needs 1 x 1"},
      {"output unknown state", head + "  - {name: a, type: gauss_markov, sigma: 1, tau: 1}\noutputs:\n  - name: z\n    states: {a.y: 1}\n",
       6, "outputs[1].states.a.y", "no state"},
      {"output negative R", head + "  - {name: a, type: gauss_markov, sigma: 1, tau: 1}\noutputs:\n  - {name: z, states: {a.x: 1}, R: -1}\n",
       5, "outputs[1].R", "negative"},
      {"ins unknown sensor", head + "  - name: nav\n    type: ins\n    latitude_deg: 45\n    accelerometer: acc\n    gyroscope: gyr\n",
       6, "nav.accelerometer", "no block named 'acc'"},
      {"ins bad latitude", head + "  - name: nav\n    type: ins\n    latitude_deg: 95\n", 5,
       "nav.latitude_deg", "between"},
      {"group unknown process", head + "  - name: acc\n    type: accelerometer\n    bias: {process: pink}\n",
       5, "acc.bias.process", "unknown process"},
      {"group missing tau", head + "  - name: acc\n    type: accelerometer\n    bias: {process: gauss_markov, sigma: 1}\n",
       5, "acc.bias.tau", "missing"},
      {"bad time", "name: bad\ntime: sideways\nblocks:\n  - {name: a, type: random_constant, sigma: 1}\n",
       2, "time", "continuous or discrete"},
      {"discrete with filter", "name: bad\ntime: discrete\nblocks:\n  - {name: a, type: gauss_markov, sigma: 1, tau: 1}\n",
       4, "a.type", "discrete"},
      {"ar in continuous", head + "  - {name: a, type: ar, coefficients: [0.5], sigma_w: 1}\n", 3,
       "a.type", "discrete-time"},
      {"negative dt", "name: bad\ndt: -1\nblocks:\n  - {name: a, type: random_constant, sigma: 1}\n",
       2, "dt", "> 0"},
      {"bad name", "name: bad\nblocks:\n  - {name: 'a b', type: random_constant, sigma: 1}\n", 3,
       "name", "not a valid name"},
  };
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.what);
    try {
      LoadModelString(c.yaml, "bad.yaml");
      ADD_FAILURE() << "no error for: " << c.yaml;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
      EXPECT_EQ(msg.rfind("bad.yaml:", 0), 0u) << msg;
      if (c.line > 0) {
        EXPECT_EQ(e.line(), c.line) << msg;
        EXPECT_NE(msg.find("bad.yaml:" + std::to_string(c.line) + ": "), std::string::npos)
            << msg;
      } else {
        EXPECT_GT(e.line(), 0) << msg;
      }
      if (!c.key.empty()) EXPECT_NE(msg.find("key '"), std::string::npos) << msg;
      if (!c.key.empty()) EXPECT_NE(msg.find(c.key), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.problem), std::string::npos) << msg;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not an InputError: " << e.what();
    }
  }
}

TEST(ModelFile, UnreadableFileIsAnInputError) {
  EXPECT_THROW(LoadModelFile("/nonexistent/model.yaml"), InputError);
  try {
    LoadModelFile("/nonexistent/model.yaml");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/model.yaml"), std::string::npos);
  }
}

TEST(ModelFile, BlockTypesCoverEveryFilterAndTheModels) {
  const std::vector<std::string> types = ModelFileBlockTypes();
  for (const std::string& t : ShapingFilterTypeNames())
    EXPECT_NE(std::find(types.begin(), types.end(), t), types.end()) << t;
  for (const std::string t : {"custom", "accelerometer", "gyroscope", "ins", "gnss_clock"})
    EXPECT_NE(std::find(types.begin(), types.end(), t), types.end()) << t;
}

}  // namespace
}  // namespace covprop
