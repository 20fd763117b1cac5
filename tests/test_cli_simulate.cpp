// `covprop simulate`: a Monte Carlo ensemble of a YAML model against its propagated covariance.
// Checks the statistics of the bundled Example 4.9 resonator, exact merging of shards through
// the CSV sums, bad options (exit 2, no file) and SIGINT (exit 130, no file).

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_test_support.hpp"

namespace covprop {
namespace {

using test::Contains;
using test::ExpectOneErrorLine;
using test::JsonNumber;
using test::RunResult;

__extension__ typedef __int128 Int128;

const std::string kModel = std::string(COVPROP_SOURCE_DIR) + "/examples/models/custom_resonator.yaml";

// (time, state) -> (sum_x, sum_xx) as 128-bit integers from the CSV's hi/lo columns.
std::map<std::string, std::pair<Int128, Int128>> ReadSums(const std::string& path) {
  std::map<std::string, std::pair<Int128, Int128>> sums;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    if (f.size() != 12) continue;
    // value = hi * 2^64 + lo (hi signed, lo unsigned): the library's two's complement split.
    auto v = [](const std::string& hi, const std::string& lo) {
      return static_cast<Int128>(std::stoll(hi)) * (static_cast<Int128>(1) << 64) +
             static_cast<Int128>(std::stoull(lo));
    };
    sums[f[0] + "/" + f[1]] = {v(f[8], f[9]), v(f[10], f[11])};
  }
  return sums;
}

class CliSimulateTest : public test::CliFixture {};

TEST_F(CliSimulateTest, ResonatorEnsembleInsideItsBounds) {
  const std::string csv = PathOf("sim.csv");
  const RunResult r = Run({"simulate", kModel, "--runs", "400", "--duration", "8", "--dt", "0.05",
                           "--seed", "11", "--json", "--csv", csv});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(JsonNumber(r.out, "runs"), 400);
  const double checked = JsonNumber(r.out, "variances_checked");
  EXPECT_GT(checked, 100);
  EXPECT_LE(JsonNumber(r.out, "variances_outside"), 0.05 * checked);
  EXPECT_LE(JsonNumber(r.out, "nees_outside"), 0.05 * JsonNumber(r.out, "nees_checked"));
  ASSERT_TRUE(Exists(csv));
  const std::string text = test::ReadText(csv);
  EXPECT_EQ(text.rfind("time,state,sigma_propagated,sigma_ensemble", 0), 0u);
  EXPECT_TRUE(Contains(text, ",osc.pos,1,"));  // initial_sigma 1 at time 0
}

TEST_F(CliSimulateTest, ShardsMergeExactlyThroughTheCsvSums) {
  const std::vector<std::string> common = {"--duration", "2", "--dt", "0.1", "--seed", "5"};
  auto run = [&](const std::string& csv, const std::string& runs, const std::string& first) {
    std::vector<std::string> args = {"simulate", kModel, "--runs", runs, "--first-run", first,
                                     "--csv", PathOf(csv)};
    args.insert(args.end(), common.begin(), common.end());
    const RunResult r = Run(args);
    EXPECT_EQ(r.code, 0) << r.err;
    return ReadSums(PathOf(csv));
  };
  const auto whole = run("whole.csv", "90", "0");
  const auto a = run("a.csv", "40", "0");
  const auto b = run("b.csv", "50", "40");
  ASSERT_FALSE(whole.empty());
  ASSERT_EQ(whole.size(), a.size());
  for (const auto& [key, sums] : whole) {
    EXPECT_TRUE(a.at(key).first + b.at(key).first == sums.first) << key;
    EXPECT_TRUE(a.at(key).second + b.at(key).second == sums.second) << key;
  }
}

TEST_F(CliSimulateTest, BadOptionsWriteNothing) {
  const std::string csv = PathOf("sim.csv");
  const std::vector<std::vector<std::string>> cases = {
      {"simulate", kModel, "--runs", "0", "--duration", "1", "--csv", csv},
      {"simulate", kModel, "--runs", "-3", "--duration", "1", "--csv", csv},
      {"simulate", kModel, "--runs", "10", "--duration", "-1", "--csv", csv},
      {"simulate", kModel, "--runs", "10", "--duration", "nan", "--csv", csv},
      {"simulate", kModel, "--runs", "10", "--duration", "1", "--dt", "0", "--csv", csv},
      {"simulate", kModel, "--runs", "10", "--duration", "1", "--seed", "x", "--csv", csv},
      {"simulate", kModel, "--runs", "10", "--duration", "1", "--first-run", "1.5"},
      {"simulate", PathOf("missing.yaml"), "--runs", "10", "--duration", "1", "--csv", csv},
      {"simulate", kModel, "--runs", "10", "--duration", "1", "--csv", PathOf("no/dir.csv")},
  };
  for (const auto& args : cases) {
    const RunResult r = Run(args);
    EXPECT_EQ(r.code, 2) << args[3] << " " << r.err;
    ExpectOneErrorLine(r);
    EXPECT_FALSE(Exists(csv));
  }
}

TEST_F(CliSimulateTest, SigintStopsWithoutWritingTheCsv) {
#ifndef COVPROP_CLI_PATH
  GTEST_SKIP() << "covprop command-line tool not built (COVPROP_BUILD_CLI=OFF)";
#else
  if (!test::HaveProcSignalState())
    GTEST_SKIP() << "needs /proc/PID/status signal masks to know when covprop catches SIGINT";
  // A run that cannot finish (1e8 runs of 10^4 steps), interrupted once covprop has installed
  // its handler: wherever the run then is, the cancellation flag stops it through the
  // kCancelled path (not the grace-period exit), and no CSV is written.
  const std::string csv = PathOf("sim.csv");
  const std::string err_path = PathOf("stderr.txt");
  const pid_t pid = test::SpawnCovprop({"simulate", kModel, "--runs", "100000000", "--duration",
                                        "100", "--dt", "0.01", "--csv", csv},
                                       PathOf("stdout.txt"), err_path);
  ASSERT_GT(pid, 0);
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  bool sent = false;
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (!sent && test::ReadyForSigint(pid, 0)) {
      ::kill(pid, SIGINT);
      sent = true;
    }
    if (Clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      FAIL() << (sent ? "simulate did not stop after SIGINT" : "simulate never caught SIGINT");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(sent) << "simulate exited before it could be interrupted (status " << status << ")";
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 130);
  const std::string err = test::ReadText(err_path);
  EXPECT_TRUE(Contains(err, "interrupted: stopped before writing any result")) << err;
  EXPECT_FALSE(Contains(err, "did not stop in time")) << err;
  EXPECT_FALSE(Exists(csv));
#endif
}

}  // namespace
}  // namespace covprop
