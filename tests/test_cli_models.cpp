// Command tests of `covprop model export|show`, `covprop steady` and `covprop psd` on every
// bundled model (exit codes, files written, JSON fields, exit 3 naming states), and the PSD and
// autocorrelation of a first-order Gauss–Markov model against their closed forms.

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_support.hpp"
#include "covprop/core/matrix_market.hpp"
#include "covprop/models/model_file.hpp"

namespace covprop::test {
namespace {

std::string ModelPath(const std::string& name) {
  return std::string(COVPROP_SOURCE_DIR) + "/examples/models/" + name + ".yaml";
}

std::vector<std::string> BundledModels() {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(std::string(COVPROP_SOURCE_DIR) + "/examples/models"))
    if (e.path().extension() == ".yaml") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

// Models whose every state has a steady state (exit 0), the rest exit 3. white_noise has no
// state at all (nothing without a steady state: exit 0).
const std::set<std::string> kStable = {
    "ar", "custom_resonator", "damped_oscillator", "dryden_lateral",
    "dryden_lateral_first_order", "dryden_longitudinal", "dryden_vertical",
    "dryden_vertical_first_order", "first_order_gauss_markov", "gauss_markov",
    "gm_sensor_bank", "second_order_gauss_markov", "white_noise"};

class ModelCommands : public CliFixture {};

TEST_F(ModelCommands, EveryBundledModelIsListed) {
  const auto names = BundledModels();
  EXPECT_GE(names.size(), 20u);
  for (const std::string must : {"ins69", "imu_array", "gm_sensor_bank", "example48"})
    EXPECT_NE(std::find(names.begin(), names.end(), must), names.end()) << must;
}

TEST_F(ModelCommands, ShowOnEveryBundledModel) {
  for (const std::string& name : BundledModels()) {
    SCOPED_TRACE(name);
    const LoadedModel m = LoadModelFile(ModelPath(name));
    RunResult r = Run({"model", "show", ModelPath(name)});
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(Contains(r.out, "block sparsity")) << r.out;
    EXPECT_TRUE(Contains(r.out, m.blocks[0].name));
    r = Run({"model", "show", ModelPath(name), "--json"});
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(JsonNumber(r.out, "n"), static_cast<double>(m.num_states()));
    EXPECT_EQ(JsonNumber(r.out, "num_blocks"), static_cast<double>(m.blocks.size()));
    EXPECT_TRUE(Contains(r.out, "\"states\": [")) << r.out;
  }
}

TEST_F(ModelCommands, ShowDrawsTheBlockSparsityOfIns69) {
  const RunResult r = Run({"model", "show", ModelPath("ins69")});
  ASSERT_EQ(r.code, 0) << r.err;
  // nav is driven by itself, accel and gyro; the sensor blocks only by themselves (constants: 0).
  EXPECT_TRUE(Contains(r.out, "XXX  nav")) << r.out;
  EXPECT_TRUE(Contains(r.out, "...  accel")) << r.out;
  const RunResult j = Run({"model", "show", ModelPath("ins69"), "--json"});
  EXPECT_TRUE(Contains(j.out, "\"drives\": [\"nav\"]")) << j.out;
}

TEST_F(ModelCommands, ExportOnEveryBundledModel) {
  for (const std::string& name : BundledModels()) {
    if (name == "imu_array") continue;  // 609 states: 60 MB of dense files; show/steady cover it
    SCOPED_TRACE(name);
    const LoadedModel m = LoadModelFile(ModelPath(name));
    const std::string dir = PathOf("out_" + name);
    const RunResult r = Run({"model", "export", ModelPath(name), "--dt", "0.5", "--dir", dir,
                             "--json"});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(JsonNumber(r.out, "n"), static_cast<double>(m.num_states()));
    for (const std::string f : {"F.mtx", "G.mtx", "Qc.mtx", "Phi.mtx", "Qd.mtx", "P0.mtx",
                                "states.txt"})
      EXPECT_TRUE(Exists(dir + "/" + f)) << f;
    EXPECT_EQ(Exists(dir + "/H.mtx"), m.model.num_outputs() > 0);
    EXPECT_EQ(Exists(dir + "/R.mtx"), m.model.num_outputs() > 0);
    // states.txt: one full name a line, in state order.
    std::string expected;
    for (const std::string& s : m.model.states.names()) expected += s + "\n";
    EXPECT_EQ(ReadText(dir + "/states.txt"), expected);
    if (m.num_states() > 0) {
      EXPECT_EQ(ReadMatrixMarket(dir + "/F.mtx"), m.model.F);
      EXPECT_EQ(ReadMatrixMarket(dir + "/P0.mtx"), m.P0);
    }
  }
}

TEST_F(ModelCommands, ExportedPhiAndQdOfGaussMarkovMatchTheClosedForm) {
  const std::string dir = PathOf("gm");
  const RunResult r = Run({"model", "export", ModelPath("gauss_markov"), "--dt", "7", "--dir", dir});
  ASSERT_EQ(r.code, 0) << r.err;
  const double sigma = 50e-6 * 9.80665, tau = 300.0, dt = 7.0;
  const Matrix Phi = ReadMatrixMarket(dir + "/Phi.mtx");
  const Matrix Qd = ReadMatrixMarket(dir + "/Qd.mtx");
  EXPECT_NEAR(Phi(0, 0), std::exp(-dt / tau), 1e-15);
  EXPECT_NEAR(Qd(0, 0) / (sigma * sigma), 1.0 - std::exp(-2.0 * dt / tau), 1e-14);
}

TEST_F(ModelCommands, ExportRejectsBadOptions) {
  RunResult r = Run({"model", "export", ModelPath("gauss_markov"), "--dt", "0", "--dir", PathOf("x")});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  r = Run({"model", "export", ModelPath("gauss_markov"), "--dt", "1", "--dir",
           PathOf("missing/deeper")});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  r = Run({"model", "export", ModelPath("gauss_markov"), "--dir", PathOf("x")});
  EXPECT_EQ(r.code, 2);
}

TEST_F(ModelCommands, BadModelFileIsOneLineWithFileLineAndKey) {
  const std::string path = WriteText("bad.yaml", "name: bad\nblocks:\n  - name: a\n    type: gauss_markov\n"
                                                 "    sigma: 1\n    tau: -5\n");
  for (const std::vector<std::string> args :
       {std::vector<std::string>{"model", "show", path}, {"steady", path}, {"psd", path},
        {"model", "export", path, "--dt", "1", "--dir", PathOf("o")}}) {
    const RunResult r = Run(args);
    EXPECT_EQ(r.code, 2) << args[0];
    ExpectOneErrorLine(r);
    EXPECT_TRUE(Contains(r.err, path + ":6: key 'a.tau'")) << r.err;
  }
  const RunResult missing = Run({"steady", PathOf("none.yaml")});
  EXPECT_EQ(missing.code, 2);
  ExpectOneErrorLine(missing);
}

TEST_F(ModelCommands, SteadyOnEveryBundledModel) {
  for (const std::string& name : BundledModels()) {
    SCOPED_TRACE(name);
    const RunResult r = Run({"steady", ModelPath(name), "--json"});
    const bool stable = kStable.count(name) != 0;
    EXPECT_EQ(r.code, stable ? 0 : 3) << r.err;
    EXPECT_TRUE(Contains(r.out, "\"complete\": " + std::string(stable ? "true" : "false")))
        << r.out;
    if (stable) {
      EXPECT_TRUE(r.err.empty()) << r.err;
    } else {
      // A model with measurements may warn first (outages ignored, a method's fallback).
      ExpectErrorLineAfterWarnings(r);
      EXPECT_TRUE(Contains(r.err, "no steady state")) << r.err;
    }
  }
}

TEST_F(ModelCommands, SteadyGaussMarkovSigmaAndOutputFile) {
  const std::string out = PathOf("P.mtx");
  const RunResult r = Run({"steady", ModelPath("gauss_markov"), "-o", out, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const double sigma = 50e-6 * 9.80665;
  EXPECT_NEAR(JsonNumber(r.out, "sigma") / sigma, 1.0, 1e-13);
  EXPECT_TRUE(Contains(r.out, "\"units\": \"m/s^2\"")) << r.out;
  EXPECT_NEAR(ReadMatrixMarket(out)(0, 0) / (sigma * sigma), 1.0, 1e-13);
  const RunResult text = Run({"steady", ModelPath("gauss_markov")});
  EXPECT_EQ(text.code, 0);
  EXPECT_TRUE(Contains(text.out, "bias.x")) << text.out;
}

TEST_F(ModelCommands, SteadyExample49ClosedForm) {
  const std::string out = PathOf("P.mtx");
  const RunResult r = Run({"steady", ModelPath("damped_oscillator"), "-o", out});
  ASSERT_EQ(r.code, 0) << r.err;
  const Matrix P = ReadMatrixMarket(out);
  const double w2 = 4.0 + 1.0 / 25.0, c = 0.3 * 5.0 / (4.0 * w2);
  EXPECT_NEAR(P(0, 0) / c, 1.0, 1e-13);
  EXPECT_NEAR(P(1, 1) / (c * w2), 1.0, 1e-13);
  EXPECT_NEAR(P(0, 1), 0.0, 1e-15);
}

TEST_F(ModelCommands, SteadyExample48NamesTheStateAndSolvesTheStablePart) {
  const RunResult r = Run({"steady", ModelPath("example48"), "--json", "-o", PathOf("P.mtx")});
  EXPECT_EQ(r.code, 3);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, "ex.x1")) << r.err;
  EXPECT_FALSE(Contains(r.err, "ex.x2")) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"unsteady_states\": [\"ex.x1\"]")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"name\": \"ex.x2\", \"sigma\": ")) << r.out;
  EXPECT_NEAR(JsonNumber(r.out, "sigma"), 1.0, 1e-14);
  const Matrix P = ReadMatrixMarket(PathOf("P.mtx"));
  ASSERT_EQ(P.rows(), 1);
  EXPECT_NEAR(P(0, 0), 1.0, 1e-14);  // P22 = 1 (docs/references.md#corrections)
}

TEST_F(ModelCommands, SteadyIns69NamesNavigationAndSensorStates) {
  const RunResult r = Run({"steady", ModelPath("ins69")});
  EXPECT_EQ(r.code, 3);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, "nav.r.N")) << r.err;
  EXPECT_TRUE(Contains(r.err, "of 69 states")) << r.err;
  EXPECT_TRUE(Contains(r.out, "gyro.b_g.x")) << r.out;
  EXPECT_TRUE(Contains(r.out, "nav.psi.D")) << r.out;
}

TEST_F(ModelCommands, SteadySensorBankCorrelation) {
  const RunResult r = Run({"steady", ModelPath("gm_sensor_bank"), "--top", "1"});
  ASSERT_EQ(r.code, 0) << r.err;
  // The only coupled pair besides the oscillator's states is bias_x -> bias_y.
  EXPECT_TRUE(Contains(r.out, "strongest correlations")) << r.out;
}

// PSD of a first-order Gauss–Markov output: 2 sigma^2 beta / (w^2 + beta^2) (Table 4.2), and
// its autocorrelation sigma^2 exp(-beta tau).
TEST_F(ModelCommands, PsdAndAutocorrelationOfGaussMarkov) {
  const std::string csv = PathOf("gm.csv");
  const RunResult r = Run({"psd", ModelPath("first_order_gauss_markov"), "--csv", csv,
                           "--points", "50", "--omega-min", "0.01", "--omega-max", "100",
                           "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NEAR(JsonNumber(r.out, "variance"), 1.0, 1e-14);
  std::istringstream in(ReadText(csv));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "omega,psd,tau,autocorrelation");
  int rows = 0;
  const double sigma2 = 1.0, beta = 1.0;
  while (std::getline(in, line)) {
    double w, psd, tau, acf;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &w, &psd, &tau, &acf), 4) << line;
    EXPECT_NEAR(psd / (2 * sigma2 * beta / (w * w + beta * beta)), 1.0, 1e-10) << line;
    EXPECT_NEAR(acf, sigma2 * std::exp(-beta * tau), 1e-10) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 50);
}

TEST_F(ModelCommands, PsdOnEveryBundledModel) {
  for (const std::string& name : BundledModels()) {
    if (name == "imu_array") continue;  // 609 states: covered by show/steady/export
    SCOPED_TRACE(name);
    const RunResult r = Run({"psd", ModelPath(name), "--points", "20", "--json"});
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(JsonNumber(r.out, "points"), 20.0);
    EXPECT_EQ(Contains(r.out, "\"steady_state\": true"), kStable.count(name) != 0 && name != "white_noise")
        << r.out;
  }
}

TEST_F(ModelCommands, PsdOutputChoiceAndErrors) {
  RunResult r = Run({"psd", ModelPath("gm_sensor_bank"), "--output", "accel_y", "--json"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"output\": \"accel_y\"")) << r.out;
  EXPECT_EQ(JsonNumber(r.out, "white_noise_psd"), 1e-8);
  r = Run({"psd", ModelPath("gm_sensor_bank"), "--output", "bias_z.x", "--json"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NEAR(JsonNumber(r.out, "variance") / std::pow(9.80665e-3, 2), 1.0, 1e-12);
  r = Run({"psd", ModelPath("gm_sensor_bank"), "--output", "nothing"});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  r = Run({"psd", ModelPath("gauss_markov"), "--points", "1"});
  EXPECT_EQ(r.code, 2);
  r = Run({"psd", ModelPath("gauss_markov"), "--plot", PathOf("x.pdf")});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
}

TEST_F(ModelCommands, PsdPlotWithAndWithoutGnuplot) {
  const std::string png = PathOf("gm.png");
  const char* old_path = std::getenv("PATH");
  const std::string saved = old_path ? old_path : "";
  bool have_gnuplot = false;
  for (const std::string dir : {"/usr/bin", "/usr/local/bin", "/bin"})
    if (fs::exists(dir + "/gnuplot")) have_gnuplot = true;
  if (have_gnuplot) {
    const RunResult r = Run({"psd", ModelPath("gauss_markov"), "--plot", png, "--csv",
                             PathOf("gm.csv")});
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(Exists(png));
  }
  // Without gnuplot on the PATH: a clear warning, no plot, exit 0.
  ::setenv("PATH", "/nonexistent-covprop-path", 1);
  const std::string png2 = PathOf("none.png");
  const RunResult r = Run({"psd", ModelPath("gauss_markov"), "--plot", png2, "--csv",
                           PathOf("gm2.csv")});
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "gnuplot is not installed")) << r.err;
  EXPECT_FALSE(Exists(png2));
  EXPECT_TRUE(Exists(PathOf("gm2.csv")));
}

}  // namespace
}  // namespace covprop::test
