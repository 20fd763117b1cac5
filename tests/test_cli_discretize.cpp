// Command tests of `covprop discretize` and `covprop propagate`: run the built binary on small
// inputs in a temporary directory; check exit status, the one-line diagnostics, JSON fields and
// the result files against closed forms (seed Table 4.5 / docs/references.md#corrections) and
// direct loops.

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "covprop/core/matrix_market.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "cli_test_support.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

namespace fs = std::filesystem;
using test::Contains;
using test::ExpectOneErrorLine;
using test::JsonNumber;
using test::LineCount;
using test::ReadText;
using test::RelErr;
using test::RunResult;
using test::WriteMatrixFile;

class CliDiscretizeTest : public test::CliFixture {
 protected:
  void SetUp() override {
    CliFixture::SetUp();
    if (IsSkipped()) return;
    Matrix F(2, 2), Qc = Matrix::Zero(2, 2);
    F << 0, 1, 0, 0;  // double integrator, Table 4.5 row 3
    Qc(1, 1) = 0.5;
    f_ = Write("F.mtx", F);
    qc_ = Write("Qc.mtx", Qc);
    phi_ = PathOf("Phi.mtx");
    qd_ = PathOf("Qd.mtx");
  }

  // A bad-input run: exit 2, one line naming `part`, and no result file written.
  void ExpectBadInput(const std::vector<std::string>& args, const std::string& part) {
    const RunResult r = Run(args);
    EXPECT_EQ(r.code, 2) << r.err;
    ExpectOneErrorLine(r);
    EXPECT_TRUE(Contains(r.err, part)) << "expected '" << part << "' in: " << r.err;
    EXPECT_FALSE(Exists(phi_) || Exists(qd_) || Exists(PathOf("P.mtx"))) << r.err;
  }

  std::vector<std::string> DiscretizeArgs(const std::string& dt) const {
    return {"discretize", f_, qc_, "--dt", dt, "--phi", phi_, "--qd", qd_};
  }

  std::string f_, qc_, phi_, qd_;
};

// ---------------------------------------------------------------- discretize

TEST_F(CliDiscretizeTest, DoubleIntegratorClosedFormWithJson) {
  // docs/references.md#corrections, Table 4.5 row 3: Q_d = q [[dt^3/3, dt^2/2], [dt^2/2, dt]], Phi
  // = [[1, dt], [0, 1]].
  auto args = DiscretizeArgs("0.4");
  args.push_back("--json");
  const RunResult r = Run(args);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const double dt = 0.4, q = 0.5;
  Matrix phi(2, 2), qd(2, 2);
  phi << 1, dt, 0, 1;
  qd << dt * dt * dt / 3, dt * dt / 2, dt * dt / 2, dt;
  qd *= q;
  EXPECT_LT(RelErr(ReadMatrixMarket(phi_), phi), 1e-15);
  EXPECT_LT(RelErr(ReadMatrixMarket(qd_), qd), 1e-14);
  EXPECT_EQ(JsonNumber(r.out, "n"), 2);
  EXPECT_TRUE(Contains(r.out, "\"kind\": \"discretize\""));
  EXPECT_TRUE(Contains(r.out, "\"method\": \"van-loan\""));
  EXPECT_TRUE(Contains(r.out, "\"warnings\": []"));
  EXPECT_EQ(JsonNumber(r.out, "iterations"), 0);
  test::ExpectReportedTimeWithin(JsonNumber(r.out, "seconds"), r.seconds, "seconds");
  const double res = JsonNumber(r.out, "relative_residual");
  EXPECT_GE(res, 0);
  EXPECT_LT(res, 1e-14);
}

TEST_F(CliDiscretizeTest, AutoIsVanLoan) {
  auto args = DiscretizeArgs("1");
  args.insert(args.end(), {"--method", "auto", "--json"});
  const RunResult r = Run(args);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"method\": \"van-loan\""));
  Matrix qd(2, 2);  // Example 4.13 scaled by q = 0.5
  qd << 1.0 / 3, 0.5, 0.5, 1;
  EXPECT_LT(RelErr(ReadMatrixMarket(qd_), 0.5 * qd), 1e-14);
}

TEST_F(CliDiscretizeTest, Taylor1WithGAndWarning) {
  Matrix F(2, 2), G(2, 1);
  F << -1, 0.5, 0, -2;
  G << 1, 2;
  const auto f = Write("F2.mtx", F);
  const auto g = Write("G.mtx", G);
  const auto qc = Write("q1.mtx", Matrix::Constant(1, 1, 3.0));
  const double dt = 0.5;  // ||F||_1 dt = 1.25 > 0.1: warning
  const RunResult r = Run({"discretize", f, qc, "--dt", "0.5", "--g", g, "--phi", phi_, "--qd",
                           qd_, "--method", "taylor1", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "warning: ")) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"method\": \"taylor1\""));
  EXPECT_TRUE(Contains(r.out, "first order"));
  const Matrix phi = Matrix::Identity(2, 2) + dt * F;
  const Matrix qd = 3.0 * dt * G * G.transpose();
  EXPECT_LT(RelErr(ReadMatrixMarket(phi_), phi), 1e-15);
  EXPECT_LT(RelErr(ReadMatrixMarket(qd_), qd), 1e-15);
}

TEST_F(CliDiscretizeTest, TaylorOrderAndErrorEstimateInJson) {
  // Double integrator: F^2 = 0 and Q^(i) = 0 for i > 3, so order 3 is exact (Table 4.5 row 3).
  auto args = DiscretizeArgs("0.4");
  args.insert(args.end(), {"--method", "taylor", "--order", "3", "--json"});
  const RunResult r = Run(args);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"method\": \"taylor3\"")) << r.out;
  EXPECT_LT(JsonNumber(r.out, "qd_error"), 1e-15);
  const double dt = 0.4, q = 0.5;
  Matrix qd(2, 2);
  qd << dt * dt * dt / 3, dt * dt / 2, dt * dt / 2, dt;
  EXPECT_LT(RelErr(ReadMatrixMarket(qd_), q * qd), 1e-15);
  // Order 1 misses the dt^3/3 and dt^2/2 terms: the estimate says so, with a warning.
  auto first = DiscretizeArgs("0.4");
  first.insert(first.end(), {"--method", "taylor", "--order", "1", "--json"});
  const RunResult r1 = Run(first);
  ASSERT_EQ(r1.code, 0) << r1.err;
  EXPECT_GT(JsonNumber(r1.out, "qd_error"), 0.1);
  EXPECT_TRUE(Contains(r1.out, "\"method\": \"taylor1\"")) << r1.out;  // as before
  EXPECT_TRUE(Contains(r1.err, "taylor1 is poor")) << r1.err;
  // Van Loan reports null estimates.
  auto vl = DiscretizeArgs("0.4");
  vl.insert(vl.end(), {"--method", "van-loan", "--json"});
  const RunResult r2 = Run(vl);
  EXPECT_TRUE(Contains(r2.out, "\"qd_error\": null")) << r2.out;
  fs::remove(phi_);  // the bad-input checks below expect no result files
  fs::remove(qd_);
  for (const char* bad : {"0", "31", "x", "1.5", "007"}) {
    auto b = DiscretizeArgs("0.4");
    b.insert(b.end(), {"--method", "taylor", "--order", bad});
    ExpectBadInput(b, "--order");
  }
  auto wrong = DiscretizeArgs("0.4");
  wrong.insert(wrong.end(), {"--method", "van-loan", "--order", "3"});
  ExpectBadInput(wrong, "--order applies to --method taylor");
}

TEST_F(CliDiscretizeTest, StructuredMatchesVanLoanOnBlockModel) {
  // Two independent double integrators and a Gauss-Markov state driving the first one.
  Matrix F = Matrix::Zero(5, 5), Qc = Matrix::Zero(5, 5);
  F(0, 1) = 1;
  F(1, 4) = 1;
  F(2, 3) = 1;
  F(4, 4) = -0.1;
  Qc(1, 1) = 0.5;
  Qc(3, 3) = 0.25;
  Qc(4, 4) = 0.02;
  const auto f = Write("F5.mtx", F);
  const auto qc = Write("Q5.mtx", Qc);
  const RunResult a = Run({"discretize", f, qc, "--dt", "0.7", "--phi", phi_, "--qd", qd_,
                           "--method", "structured", "--json"});
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_TRUE(Contains(a.out, "\"method\": \"structured\""));
  EXPECT_EQ(JsonNumber(a.out, "blocks"), 2);
  const Matrix phi_s = ReadMatrixMarket(phi_), qd_s = ReadMatrixMarket(qd_);
  const RunResult b = Run({"discretize", f, qc, "--dt", "0.7", "--phi", phi_, "--qd", qd_,
                           "--method", "van-loan"});
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_LT(RelErr(phi_s, ReadMatrixMarket(phi_)), 1e-14);
  EXPECT_LT(RelErr(qd_s, ReadMatrixMarket(qd_)), 1e-14);
  // The second double integrator alone: Table 4.5 row 3 with q = 0.25.
  const double dt = 0.7;
  EXPECT_NEAR(qd_s(2, 2), 0.25 * dt * dt * dt / 3, 1e-16);
  EXPECT_EQ(qd_s(0, 2), 0.0);
}

TEST_F(CliDiscretizeTest, BadStepValues) {
  for (const char* dt : {"abc", "nan", "inf", "-inf", "0", "-1", "1e999", "", "1.5x", " 1",
                         "0x1p3"})
    ExpectBadInput(DiscretizeArgs(dt), "--dt");
}

TEST_F(CliDiscretizeTest, BadMethodAndMissingOptions) {
  auto args = DiscretizeArgs("1");
  args.insert(args.end(), {"--method", "euler"});
  ExpectBadInput(args, "euler");
  ExpectBadInput({"discretize", f_, qc_, "--dt", "1", "--qd", qd_}, "--phi");
  ExpectBadInput({"discretize", f_, qc_, "--dt", "1", "--phi", phi_}, "--qd");
  ExpectBadInput({"discretize", f_, qc_, "--phi", phi_, "--qd", qd_}, "--dt");
  ExpectBadInput({"discretize", f_, qc_, "--dt", "1", "--phi", phi_, "--qd", phi_}, "same file");
  ExpectBadInput({"discretize", f_, qc_, "--dt", "1", "--phi", PathOf("no/Phi.mtx"), "--qd",
                  qd_},
                 "does not exist");
}

TEST_F(CliDiscretizeTest, BadFilesAreNamed) {
  const auto missing = PathOf("missing.mtx");
  ExpectBadInput({"discretize", missing, qc_, "--dt", "1", "--phi", phi_, "--qd", qd_},
                 missing);
  const auto rect = Write("rect.mtx", Matrix::Zero(2, 3));
  ExpectBadInput({"discretize", rect, qc_, "--dt", "1", "--phi", phi_, "--qd", qd_}, rect);
  const auto q3 = Write("Q3.mtx", Matrix::Identity(3, 3));
  ExpectBadInput({"discretize", f_, q3, "--dt", "1", "--phi", phi_, "--qd", qd_}, q3);
  const auto g3 = Write("G3.mtx", Matrix::Identity(3, 1));
  ExpectBadInput({"discretize", f_, qc_, "--dt", "1", "--g", g3, "--phi", phi_, "--qd", qd_}, g3);
  const auto g21 = Write("G21.mtx", Matrix::Identity(2, 1));  // Qc must then be 1 x 1
  ExpectBadInput({"discretize", f_, qc_, "--dt", "1", "--g", g21, "--phi", phi_, "--qd", qd_},
                 qc_);
  const auto nan = WriteText("nan.mtx", "%%MatrixMarket matrix array real general\n1 1\nnan\n");
  ExpectBadInput({"discretize", nan, nan, "--dt", "1", "--phi", phi_, "--qd", qd_}, nan);
  const auto garbage = WriteText("garbage.mtx", "not a matrix\n");
  ExpectBadInput({"discretize", f_, garbage, "--dt", "1", "--phi", phi_, "--qd", qd_}, garbage);
}

TEST_F(CliDiscretizeTest, OverflowExitsOneWithoutFiles) {
  const auto f = Write("big.mtx", Matrix::Constant(1, 1, 1000.0));
  const auto q = Write("one.mtx", Matrix::Constant(1, 1, 1.0));
  const RunResult r = Run({"discretize", f, q, "--dt", "10", "--phi", phi_, "--qd", qd_});
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r);
  EXPECT_FALSE(Exists(phi_) || Exists(qd_));
}

// ---------------------------------------------------------------- propagate

TEST_F(CliDiscretizeTest, PropagateEqualsDirectLoop) {
  const Matrix Phi = test::RandomNormal(4, 4, 31) * 0.4;
  const Matrix Qd = test::RandomPsd(4, 2, 32);
  const Matrix P0 = test::RandomPsd(4, 4, 33);
  const auto a = Write("A.mtx", Phi), q = Write("Q.mtx", Qd), p0 = Write("P0.mtx", P0);
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"propagate", a, q, p0, "--steps", "25", "-o", out, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  Matrix ref = P0;
  for (int k = 0; k < 25; ++k) ref = Matrix(Phi * ref * Phi.transpose() + Qd);
  const Matrix P = ReadMatrixMarket(out);
  EXPECT_LT(RelErr(P, ref), 1e-13);
  EXPECT_TRUE(P == P.transpose());
  EXPECT_EQ(JsonNumber(r.out, "n"), 4);
  EXPECT_TRUE(Contains(r.out, "\"kind\": \"propagate\""));
  EXPECT_TRUE(Contains(r.out, "\"method\": "));
  EXPECT_TRUE(Contains(r.out, "\"warnings\": []"));
  EXPECT_EQ(JsonNumber(r.out, "relative_residual"), 0.0);  // asymmetry of an exactly symmetric P
  const double seconds = JsonNumber(r.out, "seconds");
  test::ExpectReportedTimeWithin(seconds, r.seconds, "seconds");
  EXPECT_NEAR(JsonNumber(r.out, "seconds_per_step") * 25, seconds, 1e-12 * (1 + seconds));
  EXPECT_EQ(JsonNumber(r.out, "iterations"), 25);
}

TEST_F(CliDiscretizeTest, DiscretizeThenPropagateReachesSteinSteadyState) {
  // Gauss-Markov pair (seed Table 4.5 row 2) in two states; 2000 steps of rho = e^{-0.05}.
  Matrix F(2, 2);
  F << -0.5, 0.2, 0, -1.0;
  const auto f = Write("F2.mtx", F);
  const auto q = Write("Q2.mtx", Matrix::Identity(2, 2));
  ASSERT_EQ(Run({"discretize", f, q, "--dt", "0.1", "--phi", phi_, "--qd", qd_}).code, 0);
  const auto p0 = Write("P0.mtx", Matrix::Zero(2, 2));
  const RunResult r = Run({"propagate", phi_, qd_, p0, "--steps", "2000"});  // P to stdout
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream in(r.out);
  const Matrix P = ReadMatrixMarket(in, "stdout");
  // Continuous steady state: the discrete recursion has the same fixed point.
  Matrix Pc;
  ASSERT_EQ(SolveLyapunov(EquationKind::kContinuous, F, Matrix::Identity(2, 2), &Pc).status,
            Status::kSuccess);
  EXPECT_LT(RelErr(P, Pc), 1e-12);
}

TEST_F(CliDiscretizeTest, PropagateZeroStepsGivesP0) {
  const Matrix P0 = test::RandomPsd(3, 3, 41);
  const auto a = Write("A.mtx", test::RandomNormal(3, 3, 42));
  const auto q = Write("Q.mtx", test::RandomPsd(3, 3, 43));
  const auto p0 = Write("P0.mtx", P0);
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"propagate", a, q, p0, "--steps", "0", "-o", out});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(ReadMatrixMarket(out) == P0);
}

TEST_F(CliDiscretizeTest, PropagateBadSteps) {
  const auto i2 = Write("I.mtx", Matrix::Identity(2, 2));
  const auto out = PathOf("P.mtx");
  for (const char* steps : {"-1", "1.5", "1e3", "", "abc", "+3", " 5",
                            "99999999999999999999999"})
    ExpectBadInput({"propagate", i2, i2, i2, "--steps", steps, "-o", out}, "--steps");
  ExpectBadInput({"propagate", i2, i2, i2, "-o", out}, "--steps");
}

TEST_F(CliDiscretizeTest, PropagateBadFilesAreNamed) {
  const auto i2 = Write("I.mtx", Matrix::Identity(2, 2));
  const auto i3 = Write("I3.mtx", Matrix::Identity(3, 3));
  const auto rect = Write("rect.mtx", Matrix::Zero(2, 3));
  const auto out = PathOf("P.mtx");
  ExpectBadInput({"propagate", rect, i2, i2, "--steps", "1", "-o", out}, rect);
  ExpectBadInput({"propagate", i2, i3, i2, "--steps", "1", "-o", out}, i3);
  ExpectBadInput({"propagate", i2, i2, i3, "--steps", "1", "-o", out}, i3);
  const auto missing = PathOf("missing.mtx");
  ExpectBadInput({"propagate", i2, i2, missing, "--steps", "1", "-o", out}, missing);
  const auto inf = WriteText("inf.mtx", "%%MatrixMarket matrix array real general\n1 1\ninf\n");
  const auto one = Write("one.mtx", Matrix::Identity(1, 1));
  ExpectBadInput({"propagate", one, inf, one, "--steps", "1", "-o", out}, inf);
  ExpectBadInput({"propagate", i2, i2, i2, "--steps", "1", "-o", PathOf("no/P.mtx")},
                 "does not exist");
}

TEST_F(CliDiscretizeTest, PropagateOverflowExitsOneWithoutOutput) {
  const auto a = Write("A.mtx", Matrix::Identity(2, 2) * 10.0);
  const auto i2 = Write("I.mtx", Matrix::Identity(2, 2));
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"propagate", a, i2, i2, "--steps", "1000", "-o", out});
  EXPECT_EQ(r.code, 1);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, "non-finite")) << r.err;
  EXPECT_FALSE(Exists(out));
  // To standard output: nothing printed but the error.
  const RunResult s = Run({"propagate", a, i2, i2, "--steps", "1000"});
  EXPECT_EQ(s.code, 1);
  EXPECT_EQ(s.out, "");
}

}  // namespace
}  // namespace covprop
