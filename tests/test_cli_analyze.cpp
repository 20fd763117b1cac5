// Command tests of `covprop analyze`: sigma CSV against closed forms (random walk
// P = P0 + q t, first-order Gauss-Markov), the error budget (parts sum to sigma^2, the P0 and
// noise parts equal their closed forms), JSON (the same numbers as the library call
// covprop::AnalyzeCovariance), the plot (or the note without gnuplot; no file left beside it),
// a trajectory run of the 69-state INS model, measurement updates (the CSV's update column
// against the scalar Kalman recursion, JSON update counts, --no-updates), and bad inputs (exit 2,
// one line, no files).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_support.hpp"
#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/models/model_file.hpp"
#include "walk_and_gm_model.hpp"

namespace covprop {
namespace {

using test::Contains;
using test::ExpectOneErrorLine;
using test::JsonNumber;
using test::ReadText;
using test::RunResult;
namespace fs = std::filesystem;

const char* const kModel = test::kWalkAndGmModel;
using test::GmVar;
using test::WalkVar;

std::vector<std::vector<std::string>> Csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) fields.push_back(f);
    rows.push_back(fields);
  }
  return rows;
}

class CliAnalyzeTest : public test::CliFixture {
 protected:
  void SetUp() override {
    CliFixture::SetUp();
    if (IsSkipped()) return;
    model_ = WriteText("model.yaml", kModel);
  }
  void ExpectBadInput(const std::vector<std::string>& args, const std::string& part) {
    const RunResult r = Run(args);
    EXPECT_EQ(r.code, 2) << r.err;
    ExpectOneErrorLine(r);
    EXPECT_TRUE(Contains(r.err, part)) << "expected '" << part << "' in: " << r.err;
    EXPECT_FALSE(Exists(PathOf("s.csv")) || Exists(PathOf("b.csv"))) << r.err;
  }
  std::string model_;
};

TEST_F(CliAnalyzeTest, SigmasAndBudgetMatchClosedForms) {
  const RunResult r = Run({"analyze", model_, "--csv", PathOf("s.csv"), "--budget",
                           PathOf("b.csv"), "--record-every", "1"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "walk.x")) << r.out;
  EXPECT_TRUE(Contains(r.out, "error budget")) << r.out;
  const auto rows = Csv(ReadText(PathOf("s.csv")));
  ASSERT_EQ(rows.size(), 12u);  // header + t = 0, 1, ..., 10
  EXPECT_EQ(rows[0], (std::vector<std::string>{"time", "walk.x", "gm.y"}));
  for (size_t k = 1; k < rows.size(); ++k) {
    const double t = std::stod(rows[k][0]);
    EXPECT_NEAR(t, static_cast<double>(k - 1), 1e-12);
    EXPECT_NEAR(std::stod(rows[k][1]), std::sqrt(WalkVar(t)), 1e-9) << t;
    EXPECT_NEAR(std::stod(rows[k][2]), std::sqrt(GmVar(t)), 1e-9) << t;
  }
  // Budget: at every epoch, the variances of a state sum to sigma^2; at t = 10 the walk's
  // parts are P0 = 4 and the noise q t = 3.
  const auto b = Csv(ReadText(PathOf("b.csv")));
  ASSERT_GT(b.size(), 2u);
  EXPECT_EQ(b[0], (std::vector<std::string>{"time", "state", "unit", "sigma", "source",
                                             "variance", "percent"}));
  std::map<std::pair<std::string, std::string>, double> sum;
  std::map<std::pair<std::string, std::string>, double> sigma;
  for (size_t k = 1; k < b.size(); ++k) {
    ASSERT_EQ(b[k].size(), 7u);
    const auto key = std::make_pair(b[k][0], b[k][1]);
    sum[key] += std::stod(b[k][5]);
    sigma[key] = std::stod(b[k][3]);
    if (std::abs(std::stod(b[k][0]) - 10.0) < 1e-12 && b[k][1] == "walk.x") {
      if (b[k][4] == "P0:walk") EXPECT_NEAR(std::stod(b[k][5]), 4.0, 1e-9);
      if (Contains(b[k][4], "noise:")) {
        const double v = std::stod(b[k][5]);
        EXPECT_TRUE(std::abs(v - 3.0) < 1e-9 || std::abs(v) < 1e-15) << b[k][4] << " " << v;
      }
    }
  }
  for (const auto& [key, s] : sum) EXPECT_NEAR(s, sigma[key] * sigma[key], 1e-8 * s);
}

TEST_F(CliAnalyzeTest, JsonAndDefaultsFromTheModelFile) {
  const RunResult r = Run({"analyze", model_, "--duration", "4", "--dt", "0.25", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"kind\": \"analyze\"")) << r.out;
  EXPECT_EQ(JsonNumber(r.out, "steps"), 16);
  EXPECT_EQ(JsonNumber(r.out, "n"), 2);
  EXPECT_LT(JsonNumber(r.out, "budget_check"), 1e-12);
  EXPECT_NEAR(JsonNumber(r.out, "walk.x"), std::sqrt(WalkVar(4)), 1e-9);
  EXPECT_NEAR(JsonNumber(r.out, "gm.y"), std::sqrt(GmVar(4)), 1e-9);
}

TEST_F(CliAnalyzeTest, JsonNumbersAreThoseOfTheLibraryCall) {
  const RunResult r = Run({"analyze", model_, "--duration", "6", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  CovarianceAnalysisOptions o;
  o.duration = 6;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(LoadModelFile(model_), o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(JsonNumber(r.out, "walk.x"), s.records.back().sigma(0));  // 17 digits: exact
  EXPECT_EQ(JsonNumber(r.out, "gm.y"), s.records.back().sigma(1));
  EXPECT_EQ(JsonNumber(r.out, "records"), static_cast<double>(s.records.size()));
  EXPECT_EQ(JsonNumber(r.out, "budget_check"), s.budget_check);
}

TEST_F(CliAnalyzeTest, PlotWithOrWithoutGnuplot) {
  const std::string svg = PathOf("sigma.svg");
  const RunResult r = Run({"analyze", model_, "--plot", svg});
  ASSERT_EQ(r.code, 0) << r.err;
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir_)) files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  if (Contains(r.err, "gnuplot is not installed")) {
    EXPECT_FALSE(Exists(svg));
    EXPECT_EQ(files, std::vector<std::string>{"model.yaml"});
  } else {
    ASSERT_TRUE(Exists(svg)) << r.err;
    EXPECT_TRUE(Contains(ReadText(svg), "<svg"));
    EXPECT_TRUE(Contains(ReadText(svg), "walk.x"));  // the legend
    EXPECT_TRUE(Contains(r.out, "plot: " + svg));
    // No data or temporary file is left beside the plot.
    EXPECT_EQ(files, (std::vector<std::string>{"model.yaml", "sigma.svg"}));
  }
  // Without gnuplot on PATH: a note, exit 0, no plot.
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  ::setenv("PATH", "/nonexistent-covprop-test", 1);
  const RunResult n = Run({"analyze", model_, "--plot", PathOf("none.png")});
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_EQ(n.code, 0) << n.err;
  EXPECT_TRUE(Contains(n.err, "gnuplot is not installed")) << n.err;
  EXPECT_FALSE(Exists(PathOf("none.png")));
}

TEST_F(CliAnalyzeTest, TrajectoryRunOfTheInsModel) {
  const std::string ins = std::string(COVPROP_SOURCE_DIR) + "/examples/models/ins69.yaml";
  // The model's own operating point (stationary, level, heading north, 45 deg): the trajectory
  // run must reproduce the time-invariant one. Heading east while accelerating at 3 m/s^2
  // (scale-factor and misalignment errors then act) changes it; a yaw alone would not, since
  // the model's horizontal errors are isotropic.
  const double lat = M_PI / 4, omega = 7.292115e-5, g = 9.80665;
  auto traj = [&](double yaw, double fx = 0.0) {
    std::ostringstream s;
    s.precision(17);
    s << "time,f_x,f_y,f_z,w_x,w_y,w_z,roll,pitch,yaw,v_N,v_E,v_D,lat,lon,h\n";
    for (int k = 0; k <= 4; ++k) {
      const double wn = omega * std::cos(lat), wd = -omega * std::sin(lat);
      const double c = std::cos(yaw), sn = std::sin(yaw);
      s << 0.5 * k << "," << fx << ",0," << -g << "," << c * wn << "," << -sn * wn << ","
        << wd << ",0,0," << yaw << ",0,0,0," << lat << ",0,0\n";
    }
    return s.str();
  };
  const auto t0 = WriteText("north.csv", traj(0));
  const auto t90 = WriteText("east.csv", traj(M_PI / 2, 3.0));
  const std::vector<std::string> base = {"analyze", ins, "--duration", "2", "--dt", "0.1",
                                         "--json"};
  auto with = [&](const std::string& file) {
    auto a = base;
    a.insert(a.end(), {"--trajectory", file});
    return a;
  };
  const RunResult plain = Run(base), north = Run(with(t0)), east = Run(with(t90));
  ASSERT_EQ(plain.code, 0) << plain.err;
  ASSERT_EQ(north.code, 0) << north.err;
  ASSERT_EQ(east.code, 0) << east.err;
  EXPECT_GE(JsonNumber(north.out, "discretizations"), 4);
  for (const char* s : {"nav.r.N", "nav.v.E", "nav.psi.D"}) {
    const double p = JsonNumber(plain.out, s), n = JsonNumber(north.out, s);
    ASSERT_TRUE(std::isfinite(p) && p > 0) << s << plain.out;
    EXPECT_NEAR(n / p, 1.0, 1e-6) << s;
  }
  EXPECT_GT(std::abs(JsonNumber(east.out, "nav.v.E") / JsonNumber(plain.out, "nav.v.E") - 1),
            1e-3);
  // A model without an ins block cannot follow a trajectory.
  ExpectBadInput({"analyze", model_, "--trajectory", t0, "--csv", PathOf("s.csv")},
                 "ins block");
  // A malformed trajectory is named with its line.
  const auto bad = WriteText("bad.csv", traj(0) + "9,1,2\n");
  ExpectBadInput({"analyze", ins, "--duration", "1", "--dt", "0.1", "--trajectory", bad},
                 "bad.csv:7: row has 3 columns");
}

// The walk + Gauss-Markov model with x measured (sigma 0.5) every second, one outage.
std::string AidedModel() {
  return std::string(kModel) + R"(measurements:
  - name: fix
    states: {walk.x: 1.0}
    sigma: 0.5
    period: 1.0
    outages: [[4.5, 6.5]]
)";
}

TEST_F(CliAnalyzeTest, UpdatesMarkPredictedAndUpdatedRows) {
  const auto aided = WriteText("aided.yaml", AidedModel());
  const RunResult r = Run({"analyze", aided, "--csv", PathOf("s.csv"), "--record-every", "1",
                           "--budget", PathOf("b.csv")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "measurement fix: 8 updates, 2 skipped in outages")) << r.out;
  // The budget lists the fixes' noise as a source; at each epoch the parts sum to sigma^2.
  const auto budget = Csv(ReadText(PathOf("b.csv")));
  double sum = 0, sigma = 0, fix_share = -1;
  for (size_t k = 1; k < budget.size(); ++k)
    if (budget[k][0] == "10" && budget[k][1] == "walk.x") {
      sigma = std::stod(budget[k][3]);
      sum += std::stod(budget[k][5]);
      if (budget[k][4] == "meas:fix") fix_share = std::stod(budget[k][6]);
    }
  EXPECT_NEAR(sum, sigma * sigma, 1e-8 * sum);
  EXPECT_GT(fix_share, 1.0);  // percent of walk.x's variance owed to the fixes' noise
  const auto rows = Csv(ReadText(PathOf("s.csv")));
  EXPECT_EQ(rows[0], (std::vector<std::string>{"time", "update", "walk.x", "gm.y"}));
  ASSERT_EQ(rows.size(), 1u + 11u + 8u);  // header, t = 0..10, a predicted row per update
  // The walk between updates grows by q (t - t_last); an update makes p r / (p + r).
  double updated = 4.0, t_last = 0.0;  // P0 of x at t = 0
  int updates = 0;
  for (size_t k = 1; k < rows.size(); ++k) {
    const double t = std::stod(rows[k][0]), x = std::stod(rows[k][2]);
    const std::string kind = rows[k][1];
    const bool epoch = t >= 1 && !(t >= 4.5 && t <= 6.5);
    if (kind == "2") {
      ++updates;
      const double p = updated + 0.3 * (t - t_last);
      updated = p * 0.25 / (p + 0.25);
      t_last = t;
      EXPECT_NEAR(x * x, updated, 1e-9 * updated) << t;  // 10 digits in the CSV
      EXPECT_EQ(rows[k - 1][0], rows[k][0]);
      EXPECT_EQ(rows[k - 1][1], "1");
      continue;
    }
    const double grown = updated + 0.3 * (t - t_last);  // predicted or propagated
    EXPECT_NEAR(x * x, grown, 1e-9 * grown) << t;
    if (kind == "1") {
      EXPECT_TRUE(epoch) << t;
    } else {
      EXPECT_EQ(kind, "0");
      EXPECT_FALSE(epoch) << t;
    }
  }
  EXPECT_EQ(updates, 8);
}

// The aided plot: the outage shaded (a grey rectangle behind the curves, #e0e0e0) and a PNG
// written and non-empty; the sawtooth's data are the CSV's predicted and updated rows
// (UpdatesMarkPredictedAndUpdatedRows), which the plot draws as one curve through both.
TEST_F(CliAnalyzeTest, AidedPlotShadesTheOutage) {
  const auto aided = WriteText("aided.yaml", AidedModel());
  const std::string svg = PathOf("aided.svg"), png = PathOf("aided.png");
  const RunResult r = Run({"analyze", aided, "--record-every", "1", "--plot", svg});
  ASSERT_EQ(r.code, 0) << r.err;
  if (Contains(r.err, "gnuplot is not installed")) GTEST_SKIP() << "no gnuplot";
  ASSERT_TRUE(Exists(svg)) << r.err;
  const std::string text = ReadText(svg);
  EXPECT_TRUE(Contains(text, "rgb(224, 224, 224)")) << "no shaded outage";
  // Without updates there is no outage to shade.
  const RunResult u =
      Run({"analyze", aided, "--record-every", "1", "--no-updates", "--plot", PathOf("u.svg")});
  ASSERT_EQ(u.code, 0) << u.err;
  EXPECT_FALSE(Contains(ReadText(PathOf("u.svg")), "rgb(224, 224, 224)"));
  const RunResult p = Run({"analyze", aided, "--record-every", "1", "--plot", png});
  ASSERT_EQ(p.code, 0) << p.err;
  const std::string image = ReadText(png);
  ASSERT_GT(image.size(), 1000u);
  EXPECT_EQ(image.substr(1, 3), "PNG");
}

TEST_F(CliAnalyzeTest, JsonUpdateCountsAndNoUpdatesIsTheUnaidedRun) {
  const auto aided = WriteText("aided.yaml", AidedModel());
  RunResult r = Run({"analyze", aided, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"apply_updates\": true")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"updates\": {\"fix\": {\"updates\": 8, \"skipped\": 2}}"))
      << r.out;
  CovarianceAnalysisOptions o;
  const CovarianceAnalysisSummary s = AnalyzeCovariance(LoadModelFile(aided), o);
  EXPECT_EQ(JsonNumber(r.out, "walk.x"), s.records.back().sigma(0));
  EXPECT_EQ(JsonNumber(r.out, "records"), static_cast<double>(s.records.size()));
  // --no-updates: the CSV of the model without measurements, byte for byte.
  r = Run({"analyze", aided, "--no-updates", "--csv", PathOf("a.csv"), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"apply_updates\": false")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"updates\": {}")) << r.out;
  ASSERT_EQ(Run({"analyze", model_, "--csv", PathOf("u.csv")}).code, 0);
  EXPECT_EQ(ReadText(PathOf("a.csv")), ReadText(PathOf("u.csv")));
  // --consider: the library's Schmidt-Kalman run; an unknown name is bad input.
  r = Run({"analyze", aided, "--consider", "gm,walk.x", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"consider_states\": [\"walk.x\", \"gm.y\"]")) << r.out;
  o.consider_states = {"walk.x", "gm"};
  const CovarianceAnalysisSummary c = AnalyzeCovariance(LoadModelFile(aided), o);
  EXPECT_EQ(JsonNumber(r.out, "walk.x"), c.records.back().sigma(0));
  EXPECT_GT(c.records.back().sigma(0), s.records.back().sigma(0));  // nothing estimated
  ExpectBadInput({"analyze", aided, "--consider", "nope", "--csv", PathOf("s.csv")},
                 "consider_states: no state or block named 'nope'");
  // An epoch off the step grid is bad input.
  const auto off = WriteText("off.yaml", std::string(kModel) +
                                             "measurements:\n  - {name: z, states: {walk.x: 1}, "
                                             "sigma: 1, period: 0.75}\n");
  ExpectBadInput({"analyze", off, "--csv", PathOf("s.csv")}, "measurement 'z': period 0.75");
}

// --design: the design (walk alone, the fix of walk.x) on the truth (walk + Gauss-Markov): the
// JSON true and believed sigmas are the library call's, the CSV has both; bad designs exit 2.
TEST_F(CliAnalyzeTest, DesignVersusTruth) {
  const auto truth = WriteText("truth.yaml", AidedModel());
  const auto design = WriteText("design.yaml", R"(name: design
blocks:
  - {name: walk, type: custom, states: [x], F: [[0.0]], G: [[1.0]], Qc: [[0.1]],
     initial_sigma: [2.0]}
measurements:
  - {name: fix, states: {walk.x: 1.0}, sigma: 0.4, period: 1.0}
)");
  const RunResult r =
      Run({"analyze", truth, "--design", design, "--json", "--csv", PathOf("s.csv")});
  ASSERT_EQ(r.code, 0) << r.err;
  CovarianceAnalysisOptions o;
  o.design = LoadModelFile(design);
  const CovarianceAnalysisSummary s = AnalyzeCovariance(LoadModelFile(truth), o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  const std::string json = r.out;
  const size_t believed = json.find("\"final_believed_sigma\"");
  ASSERT_NE(believed, std::string::npos) << json;
  EXPECT_EQ(JsonNumber(json, "walk.x"), s.records.back().sigma(0));  // final_sigma comes first
  EXPECT_EQ(JsonNumber(json.substr(believed), "walk.x"), s.believed_records.back().sigma(0));
  // Less process noise and a smaller fix sigma than the truth: the filter is optimistic.
  EXPECT_LT(s.believed_records.back().sigma(0), s.records.back().sigma(0));
  const auto rows = Csv(ReadText(PathOf("s.csv")));
  EXPECT_EQ(rows[0], (std::vector<std::string>{"time", "update", "walk.x", "believed:walk.x"}));
  const auto bad = WriteText("bad.yaml", R"(name: bad
blocks:
  - {name: other, type: custom, states: [x], F: [[0.0]], initial_sigma: [1.0]}
)");
  fs::remove(PathOf("s.csv"));
  ExpectBadInput({"analyze", truth, "--design", bad, "--csv", PathOf("s.csv")},
                 "design: state 'other.x' is not a state of the truth model");
}

TEST_F(CliAnalyzeTest, BadInputs) {
  const std::string s = PathOf("s.csv");
  ExpectBadInput({"analyze", PathOf("missing.yaml"), "--csv", s}, "missing.yaml");
  ExpectBadInput({"analyze", model_, "--duration", "abc", "--csv", s}, "--duration");
  ExpectBadInput({"analyze", model_, "--duration", "-1", "--csv", s}, "--duration");
  ExpectBadInput({"analyze", model_, "--duration", "nan", "--csv", s}, "--duration");
  ExpectBadInput({"analyze", model_, "--dt", "0", "--csv", s}, "--dt");
  ExpectBadInput({"analyze", model_, "--duration", "1.3", "--dt", "0.5", "--csv", s},
                 "whole number");
  ExpectBadInput({"analyze", model_, "--record-every", "0.3", "--csv", s}, "--record-every");
  ExpectBadInput({"analyze", model_, "--plot", PathOf("x.jpg"), "--csv", s}, ".png or .svg");
  ExpectBadInput({"analyze", model_, "--csv", PathOf("nodir/s.csv")}, "nodir");
  const auto broken = WriteText("broken.yaml", "name: x\nblocks:\n  - name: a\n    type: nope\n");
  ExpectBadInput({"analyze", broken, "--duration", "1", "--dt", "1", "--csv", s}, "broken.yaml:");
  const auto no_dt = WriteText("nodt.yaml", std::string(kModel).replace(
                                                std::string(kModel).find("dt: 0.5\n"), 8, ""));
  ExpectBadInput({"analyze", no_dt, "--csv", s}, "--dt is required");
}

}  // namespace
}  // namespace covprop
