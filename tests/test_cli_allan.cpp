// `covprop allan`: theory CSV against the closed form, data CSV with bounds and a fit whose
// model file reloads, bad input exits 2 with one line.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_support.hpp"

namespace covprop {
namespace {

using test::Contains;
using test::ExpectOneErrorLine;
using test::RunResult;

std::vector<std::vector<double>> ReadCsv(const std::string& text, std::string* header) {
  std::stringstream ss(text);
  std::string line;
  std::getline(ss, *header);
  std::vector<std::vector<double>> rows;
  while (std::getline(ss, line)) {
    std::vector<double> row;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

class CliAllanTest : public test::CliFixture {};

TEST_F(CliAllanTest, TheoryOfGaussMarkovModel) {
  const std::string model = std::string(COVPROP_SOURCE_DIR) + "/examples/models/gauss_markov.yaml";
  const RunResult r = Run({"allan", model, "--output", "bias.y", "--tau-min", "30", "--tau-max",
                           "3000", "--points", "7"});
  ASSERT_EQ(r.code, 0) << r.err;
  std::string header;
  const auto rows = ReadCsv(r.out, &header);
  EXPECT_EQ(header, "tau,avar,adev");
  ASSERT_EQ(rows.size(), 7u);
  const double sigma = 50e-6 * 9.80665, tc = 300.0;
  for (const auto& row : rows) {
    const double T = row[0], a = T / tc;
    const double want = 2 * sigma * sigma * tc / T * (1 - tc / (2 * T) * (3 - 4 * std::exp(-a) + std::exp(-2 * a)));
    EXPECT_NEAR(row[1], want, 1e-9 * want);
    EXPECT_NEAR(row[2], std::sqrt(want), 1e-9 * std::sqrt(want));
  }
}

TEST_F(CliAllanTest, DataWithFitAndModelFile) {
  // White rate noise of PSD q sampled at 100 Hz: AVAR = q / tau.
  const double q = 4e-6, rate = 100.0;
  std::mt19937_64 gen(7);
  std::normal_distribution<double> nd;
  std::ofstream f(PathOf("data.csv"));
  f << "time,gx\n";
  for (int k = 0; k < 200000; ++k) f << k / rate << ',' << nd(gen) * std::sqrt(q * rate) << '\n';
  f.close();
  const RunResult r = Run({"allan", PathOf("data.csv"), "--rate", "100", "--fit", "white",
                           "--model-out", PathOf("fit.yaml"), "--csv", PathOf("a.csv")});
  ASSERT_EQ(r.code, 0) << r.err;
  std::string header;
  const auto rows = ReadCsv(test::ReadText(PathOf("a.csv")), &header);
  EXPECT_EQ(header, "tau,avar,adev,avar_lower,avar_upper,edf,fit_avar,fit_adev");
  ASSERT_GT(rows.size(), 10u);
  int inside = 0;
  for (const auto& row : rows) {
    EXPECT_LT(row[3], row[1]);
    EXPECT_GT(row[4], row[1]);
    inside += (q / row[0] >= row[3] && q / row[0] <= row[4]);
    EXPECT_NEAR(row[6], q / row[0], 0.05 * q / row[0]);  // the fitted q within 5 %
  }
  EXPECT_GE(inside, static_cast<int>(0.6 * rows.size()));
  // The model file reloads: its theory equals the fitted curve.
  const RunResult t = Run({"allan", PathOf("fit.yaml"), "--output", "fitted_gx", "--tau-min", "0.01",
                           "--tau-max", "10", "--points", "3"});
  ASSERT_EQ(t.code, 0) << t.err;
  const auto th = ReadCsv(t.out, &header);
  ASSERT_EQ(th.size(), 3u);
  EXPECT_NEAR(th[0][1] * 0.01, rows[0][6] * rows[0][0], 1e-6 * th[0][1] * 0.01);
}

TEST_F(CliAllanTest, BadInputExitsTwo) {
  std::ofstream(PathOf("d.csv")) << "1\n2\n3\n4\n5\n";
  for (const std::vector<std::string>& args :
       std::vector<std::vector<std::string>>{{"allan", PathOf("d.csv")},
                                             {"allan", PathOf("d.csv"), "--rate", "-1"},
                                             {"allan", PathOf("d.csv"), "--rate", "1", "--fit", "pink"},
                                             {"allan", PathOf("missing.csv"), "--rate", "1"},
                                             {"allan", PathOf("d.csv"), "--rate", "1", "--model-out", PathOf("m.yaml")}}) {
    const RunResult r = Run(args);
    EXPECT_EQ(r.code, 2) << args[1] << " " << r.err;
    ExpectOneErrorLine(r);
  }
}

}  // namespace
}  // namespace covprop
