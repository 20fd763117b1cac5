// `covprop riccati`: closed forms through the tool (P, the gain, the filtered covariance, S and
// E), the JSON keys, standard output, exit statuses 2 (bad input naming the file) and 3 (no
// stabilizing solution naming the mode) with nothing written.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "cli_test_support.hpp"
#include "covprop/core/matrix_market.hpp"
#include "covprop/core/types.hpp"

namespace covprop {
namespace {

using test::Contains;
using test::JsonNumber;
using test::RunResult;

constexpr double kEps = 2.220446049250313e-16;

class CliRiccatiTest : public test::CliFixture {};

Matrix M1(double v) { return Matrix::Constant(1, 1, v); }

// Continuous scalar closed form p = (f + sqrt(f^2 + q c^2 / r)) r / c^2.
double ScalarCare(double f, double c, double q, double r) {
  return (f + std::sqrt(f * f + q * c * c / r)) * r / (c * c);
}

TEST_F(CliRiccatiTest, ContinuousScalarClosedFormWithGainAndJson) {
  const double f = 0.5, c = 2.0, q = 3.0, r = 0.25;
  const auto a = Write("F.mtx", M1(f)), cm = Write("C.mtx", M1(c)), qm = Write("Q.mtx", M1(q)),
             rm = Write("R.mtx", M1(r));
  const auto out = PathOf("P.mtx"), gain = PathOf("K.mtx");
  const RunResult res =
      Run({"riccati", "continuous", a, cm, qm, rm, "-o", out, "--gain", gain, "--json"});
  ASSERT_EQ(res.code, 0) << res.err;
  EXPECT_EQ(res.err, "");
  const double exact = ScalarCare(f, c, q, r);
  const Matrix P = ReadMatrixMarket(out), K = ReadMatrixMarket(gain);
  EXPECT_NEAR(P(0, 0), exact, 4 * kEps * exact);
  EXPECT_NEAR(K(0, 0), exact * c / r, 8 * kEps * exact * c / r);
  EXPECT_EQ(JsonNumber(res.out, "n"), 1);
  EXPECT_EQ(JsonNumber(res.out, "p"), 1);
  EXPECT_LE(JsonNumber(res.out, "relative_residual"), 1e-15);
  EXPECT_GT(JsonNumber(res.out, "rcond_estimate"), 0.0);
  EXPECT_NEAR(JsonNumber(res.out, "spectral_abscissa"), -std::sqrt(f * f + q * c * c / r), 1e-12);
  for (const char* key : {"\"command\": \"riccati\"", "\"kind\": \"continuous\"",
                          "\"method\": \"doubling\"", "\"status\": \"success\"",
                          "\"warnings\": []", "\"closed_loop_eigenvalues\": [[", "\"seconds\": ",
                          "\"iterations\": ", "\"modes\": []", "\"posterior\": null"})
    EXPECT_TRUE(Contains(res.out, key)) << key << "\n" << res.out;
}

// c^2 P^2 + b P - q r = 0 with b = r (1 - a^2) - q c^2; P+ = P r / (c^2 P + r).
TEST_F(CliRiccatiTest, DiscreteScalarPosteriorAndStdout) {
  const double av = 1.2, c = 1.0, q = 0.5, r = 2.0;
  const auto a = Write("A.mtx", M1(av)), cm = Write("C.mtx", M1(c)), qm = Write("Q.mtx", M1(q)),
             rm = Write("R.mtx", M1(r));
  const double b = r * (1 - av * av) - q * c * c;
  const double exact = (std::sqrt(b * b + 4 * c * c * q * r) - b) / (2 * c * c);
  for (const char* method : {"auto", "doubling", "newton", "schur"}) {
    const auto out = PathOf("P.mtx"), post = PathOf("Pf.mtx");
    const RunResult res = Run({"riccati", "discrete", a, cm, qm, rm, "-o", out, "--posterior",
                               post, "--method", method, "--json"});
    ASSERT_EQ(res.code, 0) << method << ": " << res.err;
    const Matrix P = ReadMatrixMarket(out), Pf = ReadMatrixMarket(post);
    EXPECT_NEAR(P(0, 0), exact, 8 * kEps * exact) << method;
    EXPECT_NEAR(Pf(0, 0), exact * r / (c * c * exact + r), 8 * kEps * exact) << method;
    EXPECT_TRUE(Contains(res.out, std::string("\"requested_method\": \"") + method + "\""));
  }
  const RunResult s = Run({"riccati", "discrete", a, cm, qm, rm});
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_EQ(s.out, test::ReadText(PathOf("P.mtx")));
}

// S and E: a e p + e p a - (e p c + s)^2 / r + q = 0 is the standard scalar equation with
// f = a/e - (s/e) c / r and q' = (q - s^2 / r) / e^2.
TEST_F(CliRiccatiTest, CrossCovarianceAndDescriptorScalar) {
  const double av = -0.3, e = 2.0, c = 1.5, q = 2.0, r = 0.5, s = 0.4;
  const auto a = Write("A.mtx", M1(av)), cm = Write("C.mtx", M1(c)), qm = Write("Q.mtx", M1(q)),
             rm = Write("R.mtx", M1(r)), sm = Write("S.mtx", M1(s)), em = Write("E.mtx", M1(e));
  const auto out = PathOf("P.mtx");
  const RunResult res = Run({"riccati", "continuous", a, cm, qm, rm, "--s", sm, "--e", em, "-o",
                             out, "--json", "--method", "schur"});
  ASSERT_EQ(res.code, 0) << res.err;
  const double exact = ScalarCare(av / e - (s / e) * c / r, c, (q - s * s / r) / (e * e), r);
  EXPECT_NEAR(ReadMatrixMarket(out)(0, 0), exact, 1e-14 * exact);
  EXPECT_TRUE(Contains(res.out, "\"generalized\": true"));
  EXPECT_TRUE(Contains(res.out, "\"cross_covariance\": true"));
  EXPECT_TRUE(Contains(res.out, "\"method\": \"schur\""));
}

TEST_F(CliRiccatiTest, NoStabilizingSolutionExitsThreeNamingTheMode) {
  Matrix A = Matrix::Zero(2, 2), C(1, 2);
  A(0, 0) = 0.7;
  A(1, 1) = -1.0;
  C << 0, 1;
  const auto a = Write("A.mtx", A), cm = Write("C.mtx", C),
             qm = Write("Q.mtx", Matrix::Identity(2, 2)), rm = Write("R.mtx", M1(1));
  const auto out = PathOf("P.mtx");
  const RunResult res = Run({"riccati", "continuous", a, cm, qm, rm, "-o", out, "--json"});
  EXPECT_EQ(res.code, 3) << res.err;
  test::ExpectOneErrorLine(res);
  EXPECT_TRUE(Contains(res.err, "no stabilizing solution")) << res.err;
  EXPECT_TRUE(Contains(res.err, "0.7 (not seen by the measurements)")) << res.err;
  EXPECT_TRUE(Contains(res.out, "\"status\": \"no-unique-solution\"")) << res.out;
  EXPECT_TRUE(Contains(res.out, "\"undetectable\": true")) << res.out;
  EXPECT_FALSE(Exists(out));
}

TEST_F(CliRiccatiTest, BadInputExitsTwoNamingTheFile) {
  const auto a = Write("A.mtx", -Matrix::Identity(2, 2)), cm = Write("C.mtx", Matrix::Ones(1, 2)),
             qm = Write("Q.mtx", Matrix::Identity(2, 2)), rm = Write("R.mtx", M1(1));
  const auto rneg = Write("Rneg.mtx", M1(-1)), c3 = Write("C3.mtx", Matrix::Ones(1, 3));
  const auto out = PathOf("P.mtx");
  struct Case {
    std::vector<std::string> args;
    std::string needle;
  };
  const Case cases[] = {
      {{"riccati", "continuous", a, cm, qm, rneg, "-o", out}, rneg + ": R must be symmetric positive definite"},
      {{"riccati", "discrete", a, cm, qm, rneg, "-o", out}, rneg + ": R must be symmetric positive semidefinite"},
      {{"riccati", "continuous", a, c3, qm, rm, "-o", out}, c3 + ": C is 1 x 3"},
      {{"riccati", "continuous", a, cm, qm, c3, "-o", out}, c3 + ": R is 1 x 3"},
      {{"riccati", "continuous", a, cm, qm, rm, "--method", "sda", "-o", out}, "unknown method 'sda'"},
      {{"riccati", "continuous", a, cm, qm, rm, "--posterior", out}, "only defined for discrete"},
      {{"riccati", "sideways", a, cm, qm, rm, "-o", out}, "unknown equation kind"},
      {{"riccati", "continuous", a, cm, PathOf("missing.mtx"), rm, "-o", out}, "missing.mtx"},
  };
  for (const Case& k : cases) {
    const RunResult res = Run(k.args);
    EXPECT_EQ(res.code, 2) << k.needle << ": " << res.err;
    test::ExpectOneErrorLine(res);
    EXPECT_TRUE(Contains(res.err, k.needle)) << res.err;
    EXPECT_FALSE(Exists(out));
  }
}

}  // namespace
}  // namespace covprop
