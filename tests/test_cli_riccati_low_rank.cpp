// `covprop riccati continuous A.mtx C.mtx R.mtx --b B.mtx --factor Z.mtx`: the low-rank form
// (RADI) through the tool: a closed form with E, the gain and the JSON keys; agreement with the
// dense form of the same command; exit 2 naming the file for bad input; exit 1 with one line and
// nothing written when no stabilizing solution is found.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "cli_test_support.hpp"
#include "covprop/core/matrix_market.hpp"
#include "covprop/core/types.hpp"

namespace covprop {
namespace {

using test::Contains;
using test::JsonNumber;
using test::RunResult;

class CliRiccatiLowRankTest : public test::CliFixture {};

Matrix M1(double v) { return Matrix::Constant(1, 1, v); }

TEST_F(CliRiccatiLowRankTest, ScalarClosedFormWithEGainAndJson) {
  // 2 a e P - e^2 c^2 P^2 / r + b^2 = 0: P = r (a e + |e| sqrt(a^2 + c^2 b^2 / r)) / (e^2 c^2).
  const double a = -0.5, e = 2.0, c = 1.5, r = 0.4, b = 0.8;
  const double exact = r * (a * e + e * std::sqrt(a * a + c * c * b * b / r)) / (e * e * c * c);
  const auto am = Write("A.mtx", M1(a)), em = Write("E.mtx", M1(e)), cm = Write("C.mtx", M1(c)),
             rm = Write("R.mtx", M1(r)), bm = Write("B.mtx", M1(b));
  const auto z = PathOf("Z.mtx"), k = PathOf("K.mtx");
  const RunResult res = Run({"riccati", "continuous", am, cm, rm, "--b", bm, "--e", em,
                             "--factor", z, "--gain", k, "--json"});
  ASSERT_EQ(res.code, 0) << res.err;
  EXPECT_EQ(res.err, "");
  const Matrix Z = ReadMatrixMarket(z), K = ReadMatrixMarket(k);
  ASSERT_EQ(Z.rows(), 1);
  const double p = (Z * Z.transpose())(0, 0);
  // The tool's tolerance: ||residual|| <= 1e-10 ||B B'||, so P to about 1e-10 here.
  EXPECT_NEAR(p, exact, 1e-9 * exact);
  EXPECT_NEAR(K(0, 0), exact * c / r, 1e-9 * exact * c / r);  // K = P C' R^-1
  EXPECT_EQ(JsonNumber(res.out, "n"), 1);
  EXPECT_EQ(JsonNumber(res.out, "p"), 1);
  EXPECT_EQ(JsonNumber(res.out, "rank"), Z.cols());
  // The residual of the written Z, evaluated here: 2 a e p - e^2 c^2 p^2 / r + b^2.
  const double res_p = std::abs(2 * a * e * p - e * e * c * c * p * p / r + b * b);
  const double den = 2 * std::abs(a * e * p) + e * e * c * c * p * p / r + b * b;
  EXPECT_LE(res_p / den, 1e-10);
  EXPECT_NEAR(JsonNumber(res.out, "relative_residual"), res_p / den, 1e-15);
  EXPECT_LE(JsonNumber(res.out, "rhs_relative_residual"), 1e-10);
  EXPECT_GE(JsonNumber(res.out, "iterations"), 1);
  for (const char* key :
       {"\"command\": \"riccati\"", "\"kind\": \"continuous\"", "\"method\": \"radi\"",
        "\"requested_method\": \"auto\"", "\"status\": \"success\"", "\"message\": \"\"",
        "\"factor\": true", "\"generalized\": true", "\"exact_residual\": true",
        "\"shifts\": [[", "\"residual_history\": [", "\"seconds\": ", "\"warnings\": []"})
    EXPECT_TRUE(Contains(res.out, key)) << key << "\n" << res.out;
  EXPECT_TRUE(Contains(res.out, "\"output\": \"" + z + "\"")) << res.out;
  EXPECT_TRUE(Contains(res.out, "\"gain\": \"" + k + "\"")) << res.out;
}

TEST_F(CliRiccatiLowRankTest, AgreesWithTheDenseForm) {
  // A small stable nonsymmetric problem with E: Z Z' from --b against P from the dense command
  // with Q = B B'.
  Matrix A(5, 5), E = Matrix::Identity(5, 5), B(5, 2), C(2, 5);
  A << -4, 1, 0, 0.5, 0, 0.3, -3, 1, 0, 0, 0, -0.7, -5, 1, 0, 0, 0, 0.2, -2, 1, 0.1, 0, 0, -1,
      -6;
  E(0, 1) = 0.2;
  E(3, 3) = 1.5;
  B << 1, 0, 0.5, 1, 0, -1, 2, 0, 0, 1;
  C << 1, 0, 1, 0, 0, 0, 1, 0, 0, -1;
  Matrix R(2, 2);
  R << 2, 0.3, 0.3, 1;
  const auto am = Write("A.mtx", A), em = Write("E.mtx", E), bm = Write("B.mtx", B),
             cm = Write("C.mtx", C), rm = Write("R.mtx", R),
             qm = Write("Q.mtx", B * B.transpose());
  const auto z = PathOf("Z.mtx"), pm = PathOf("P.mtx");
  const RunResult lr =
      Run({"riccati", "continuous", am, cm, rm, "--b", bm, "--e", em, "--factor", z});
  ASSERT_EQ(lr.code, 0) << lr.err;
  const RunResult dense = Run({"riccati", "continuous", am, cm, qm, rm, "--e", em, "-o", pm});
  ASSERT_EQ(dense.code, 0) << dense.err;
  const Matrix Z = ReadMatrixMarket(z), P = ReadMatrixMarket(pm);
  EXPECT_LE(test::RelErr(Z * Z.transpose(), P), 1e-9);
}

TEST_F(CliRiccatiLowRankTest, BadInputExitsTwoNamingTheFile) {
  const auto am = Write("A.mtx", -Matrix::Identity(2, 2)), cm = Write("C.mtx", Matrix::Ones(1, 2)),
             rm = Write("R.mtx", M1(1)), bm = Write("B.mtx", Matrix::Ones(2, 1)),
             qm = Write("Q.mtx", Matrix::Identity(2, 2));
  const auto rneg = Write("Rneg.mtx", M1(-1)), c3 = Write("C3.mtx", Matrix::Ones(1, 3)),
             b3 = Write("B3.mtx", Matrix::Ones(3, 1)), e3 = Write("E3.mtx", Matrix::Identity(3, 3)),
             r2 = Write("R2.mtx", Matrix::Identity(2, 2));
  const auto bnan = WriteText("Bnan.mtx", "%%MatrixMarket matrix array real general\n2 1\n1\nnan\n");
  const auto z = PathOf("Z.mtx");
  struct Case {
    std::vector<std::string> args;
    std::string needle;
  };
  const Case cases[] = {
      {{"riccati", "discrete", am, cm, rm, "--b", bm, "--factor", z}, "low-rank form: continuous only"},
      {{"riccati", "continuous", am, cm, rneg, "--b", bm, "--factor", z}, rneg + ": R must be symmetric positive definite"},
      {{"riccati", "continuous", am, c3, rm, "--b", bm, "--factor", z}, c3 + ": C is 1 x 3"},
      {{"riccati", "continuous", am, cm, r2, "--b", bm, "--factor", z}, r2 + ": R is 2 x 2"},
      {{"riccati", "continuous", am, cm, rm, "--b", b3, "--factor", z}, b3 + ": B is 3 x 1"},
      {{"riccati", "continuous", am, cm, rm, "--b", bm, "--e", e3, "--factor", z}, e3 + ": E is 3 x 3"},
      {{"riccati", "continuous", am, cm, rm, "--b", bnan, "--factor", z}, "Bnan.mtx"},
      {{"riccati", "continuous", am, cm, rm, "--b", bm}, "needs --factor"},
      {{"riccati", "continuous", am, cm, qm, rm, "--b", bm, "--factor", z}, "not Q.mtx"},
      {{"riccati", "continuous", am, cm, rm, "--b", bm, "--factor", z, "--s", cm}, "S = 0"},
      {{"riccati", "continuous", am, cm, rm, "--b", bm, "--factor", z, "-o", PathOf("P.mtx")}, "-o"},
      {{"riccati", "continuous", am, cm, rm, "--b", bm, "--factor", z, "--method", "doubling"}, "unknown method 'doubling'"},
      {{"riccati", "continuous", am, cm, qm, rm, "--factor", z}, "--factor needs --b"},
      {{"riccati", "continuous", am, cm, rm, "--b", PathOf("missing.mtx"), "--factor", z}, "missing.mtx"},
  };
  for (const Case& k : cases) {
    const RunResult res = Run(k.args);
    EXPECT_EQ(res.code, 2) << k.needle << ": " << res.err;
    test::ExpectOneErrorLine(res);
    EXPECT_TRUE(Contains(res.err, k.needle)) << k.needle << ": " << res.err;
    EXPECT_FALSE(Exists(z));
  }
}

TEST_F(CliRiccatiLowRankTest, NoStabilizingSolutionExitsOneWritingNothing) {
  // The mode 0.7 is unstable, driven by B and not seen by C: no stabilizing solution.
  Matrix A = Matrix::Zero(3, 3);
  A.diagonal() << 0.7, -1.0, -2.0;
  const auto am = Write("A.mtx", A), cm = Write("C.mtx", (Matrix(1, 3) << 0, 1, 1).finished()),
             rm = Write("R.mtx", M1(1)), bm = Write("B.mtx", Matrix::Ones(3, 1));
  const auto z = PathOf("Z.mtx");
  const RunResult res =
      Run({"riccati", "continuous", am, cm, rm, "--b", bm, "--factor", z, "--json"});
  EXPECT_EQ(res.code, 1) << res.err;
  test::ExpectOneErrorLine(res);
  EXPECT_TRUE(Contains(res.err, "(method radi)")) << res.err;
  EXPECT_FALSE(Contains(res.out, "\"status\": \"success\"")) << res.out;
  EXPECT_FALSE(Exists(z));
}

}  // namespace
}  // namespace covprop
