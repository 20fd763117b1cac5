// Command tests of the `covprop` tool: run the built binary on small inputs written to a
// temporary directory and check exit status, stdout, stderr and result files against closed
// forms and an independent Kronecker-product solve.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <fcntl.h>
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

Matrix Scalar(double x) { return Matrix::Constant(1, 1, x); }

Matrix Kron(const Matrix& a, const Matrix& b) {
  Matrix k(a.rows() * b.rows(), a.cols() * b.cols());
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j)
      k.block(i * b.rows(), j * b.cols(), b.rows(), b.cols()) = a(i, j) * b;
  return k;
}

// Reference P from the vectorized equation, vec(A X B) = (B' kron A) vec(X):
// continuous A P E' + E P A' + Q = 0, discrete A P A' - E P E' + Q = 0 (E = I by default).
Matrix ReferenceSolve(bool continuous, const Matrix& A, const Matrix& Q,
                      const Matrix* E = nullptr) {
  const Eigen::Index n = A.rows();
  const Matrix I = Matrix::Identity(n, n);
  const Matrix& e = E ? *E : I;
  const Matrix op = continuous ? Matrix(Kron(e, A) + Kron(A, e)) : Matrix(Kron(A, A) - Kron(e, e));
  const Vector q = Eigen::Map<const Vector>(Q.data(), n * n);
  const Vector p = op.fullPivLu().solve(-q);
  return Eigen::Map<const Matrix>(p.data(), n, n);
}

class CliTest : public test::CliFixture {
 protected:
  // A stable 3 x 3 continuous problem with PSD Q (every method applies).
  void StableContinuous3(Matrix* F, Matrix* Q) {
    *F = test::RandomStableContinuous(3, 11);
    *Q = test::RandomPsd(3, 3, 12);
  }
};

// ---------------------------------------------------------------- solved cases (exit 0)

TEST_F(CliTest, Example47ScalarContinuous) {
  // Seed Example 4.7: F = -1, Q = 1, so -2P + 1 = 0 and P = 1/2.
  const auto a = Write("F.mtx", Scalar(-1));
  const auto q = Write("Q.mtx", Scalar(1));
  const RunResult r = Run({"lyap", "continuous", a, q});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  std::istringstream in(r.out);
  const Matrix P = ReadMatrixMarket(in, "stdout");
  ASSERT_EQ(P.rows(), 1);
  ASSERT_EQ(P.cols(), 1);
  EXPECT_NEAR(P(0, 0), 0.5, 1e-15);
}

TEST_F(CliTest, Example49ResonatorClosedForm) {
  // Seed Example 4.9 (checked as printed, docs/references.md#correct-as-printed-checked):
  // P = q tau / (4 (w^2 + tau^-2)) diag(1, w^2 + tau^-2) for F = [0 1; -(w^2 + tau^-2) -2/tau].
  const double w = 2.0, tau = 5.0, q = 0.3;
  const double a2 = w * w + 1.0 / (tau * tau);
  Matrix F(2, 2), Q = Matrix::Zero(2, 2);
  F << 0, 1, -a2, -2 / tau;
  Q(1, 1) = q;
  const Matrix expected = (q * tau / (4 * a2)) * Vector(Eigen::Vector2d(1, a2)).asDiagonal();
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", F), Write("Q.mtx", Q), "-o", out});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "");  // the matrix went to the file
  const Matrix P = ReadMatrixMarket(out);
  ASSERT_EQ(P.rows(), 2);
  ASSERT_EQ(P.cols(), 2);
  EXPECT_LT((P - expected).cwiseAbs().maxCoeff(), 1e-15 * expected.norm()) << P;
}

TEST_F(CliTest, DiscreteScalarClosedForm) {
  // P = a^2 P + q  =>  P = q / (1 - a^2).
  const double a = 0.5, q = 2.0;
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "discrete", Write("A.mtx", Scalar(a)),
                           Write("Q.mtx", Scalar(q)), "-o", out});
  ASSERT_EQ(r.code, 0) << r.err;
  const Matrix P = ReadMatrixMarket(out);
  EXPECT_NEAR(P(0, 0), q / (1 - a * a), 1e-15);
}

// Regression: a skew-symmetric matrix as scipy.io.mmwrite writes it (banner `skew-symmetric`,
// strictly lower triangle) was refused with exit 2. A = 0.5 J with J the 90-degree rotation:
// A P A' = 0.25 J P J', so Q = I gives P = I / (1 - 0.25) = (4/3) I.
TEST_F(CliTest, SkewSymmetricInputAsScipyWritesIt) {
  const auto A = WriteText("A.mtx",
                           "%%MatrixMarket matrix coordinate real skew-symmetric\n"
                           "%\n2 2 1\n2 1 5.0000000000000000e-01\n");
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "discrete", A, Write("Q.mtx", Matrix::Identity(2, 2)), "-o",
                           out});
  ASSERT_EQ(r.code, 0) << r.err;
  const Matrix P = ReadMatrixMarket(out);
  EXPECT_LT((P - (4.0 / 3.0) * Matrix::Identity(2, 2)).cwiseAbs().maxCoeff(), 1e-15) << P;
  // pattern and complex files are refused with one line naming the file and the field.
  const auto pattern = WriteText("pat.mtx",
                                 "%%MatrixMarket matrix coordinate pattern general\n1 1 1\n1 1\n");
  const RunResult p = Run({"lyap", "discrete", pattern, Write("Q1.mtx", Scalar(1))});
  EXPECT_EQ(p.code, 2);
  EXPECT_TRUE(Contains(p.err, "pat.mtx:1: field 'pattern' is not supported")) << p.err;
  EXPECT_EQ(std::count(p.err.begin(), p.err.end(), '\n'), 1) << p.err;
}

TEST_F(CliTest, Problem427UniqueButNotCovariance) {
  // Seed Problem 4.27: F = Q = 1 has the unique solution P = -1/2, which is no covariance.
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", Scalar(1)),
                           Write("Q.mtx", Scalar(1)), "-o", out, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "warning: ")) << r.err;
  EXPECT_TRUE(Contains(r.err, "covariance")) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"is_covariance\": false")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"stable\": false")) << r.out;
  EXPECT_NEAR(ReadMatrixMarket(out)(0, 0), -0.5, 1e-15);
}

TEST_F(CliTest, Problem428NoUniqueSolution) {
  // Seed Problem 4.28: P = P + 1 has no solution; the eigenvalue pair (1, 1) has l_i l_j = 1.
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "discrete", Write("A.mtx", Scalar(1)),
                           Write("Q.mtx", Scalar(1)), "-o", out, "--json"});
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_TRUE(Contains(r.err, "covprop: no unique solution: eigenvalues 1 and 1")) << r.err;
  EXPECT_TRUE(Contains(r.err, "l_i l_j = 1")) << r.err;
  EXPECT_FALSE(fs::exists(out));
  // The summary still comes (status 3 is a result, not bad input), without a matrix.
  EXPECT_TRUE(Contains(r.out, "\"status\": \"no-unique-solution\"")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"is_covariance\": false")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"stable\": false")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"offending_eigenvalues\": [[[1, 0], [1, 0]]]")) << r.out;
}

TEST_F(CliTest, ContinuousNoUniqueSolutionNamesEigenvalues) {
  // Eigenvalues 1 and -1 of F: l_1 + l_2 = 0 makes the Lyapunov operator singular.
  Matrix F(2, 2);
  F << 1, 0, 0, -1;
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", F),
                           Write("Q.mtx", Matrix::Identity(2, 2)), "--json"});
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_TRUE(Contains(r.err, "1 and -1") || Contains(r.err, "-1 and 1")) << r.err;
  EXPECT_TRUE(Contains(r.err, "l_i + l_j = 0")) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"offending_eigenvalues\": [[")) << r.out;
  EXPECT_FALSE(Contains(r.out, "%%MatrixMarket")) << "no matrix on failure";
}

TEST_F(CliTest, EveryMethodContinuous) {
  Matrix F, Q;
  StableContinuous3(&F, &Q);
  const Matrix ref = ReferenceSolve(true, F, Q);
  const auto a = Write("F.mtx", F);
  const auto q = Write("Q.mtx", Q);
  for (const std::string& name : LyapunovMethodNames()) {
    SCOPED_TRACE(name);
    const auto out = PathOf("P_" + name + ".mtx");
    const RunResult r = Run({"lyap", "continuous", a, q, "--method", name, "-o", out, "--json"});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_LT(RelErr(ReadMatrixMarket(out), ref), 1e-12);
    if (name != "auto") EXPECT_TRUE(Contains(r.out, "\"method\": \"" + name + "\"")) << r.out;
  }
}

TEST_F(CliTest, EveryMethodDiscrete) {
  const Matrix A = test::RandomStableDiscrete(3, 21, 0.7);
  const Matrix Q = test::RandomPsd(3, 3, 22);
  const Matrix ref = ReferenceSolve(false, A, Q);
  const auto a = Write("A.mtx", A);
  const auto q = Write("Q.mtx", Q);
  for (const std::string& name : LyapunovMethodNames()) {
    SCOPED_TRACE(name);
    const auto out = PathOf("P_" + name + ".mtx");
    const RunResult r = Run({"lyap", "discrete", a, q, "--method", name, "-o", out});
    if (name == "sign") {
      // Documented (lyapunov.hpp, docs/user-guide.md): the sign-function method solves
      // continuous equations with a stable F only, so a discrete problem is refused with
      // status 1 (not bad input: the input is fine, the method does not apply), no file.
      EXPECT_EQ(r.code, 1) << r.err;
      EXPECT_TRUE(Contains(r.err, "covprop: not-applicable")) << r.err;
      EXPECT_TRUE(Contains(r.err, "continuous")) << r.err;
      EXPECT_FALSE(fs::exists(out));
      continue;
    }
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_LT(RelErr(ReadMatrixMarket(out), ref), 1e-12);
  }
}

TEST_F(CliTest, SignMethodOnUnstableIsRefused) {
  // The sign-function method needs a stable F (lyapunov.hpp: kNotApplicable): status 1.
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", Scalar(1)),
                           Write("Q.mtx", Scalar(1)), "--method", "sign", "-o", out});
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_TRUE(Contains(r.err, "covprop: ")) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, GeneralizedWithE) {
  const Matrix A = test::RandomStableContinuous(3, 31);
  const Matrix E = Matrix::Identity(3, 3) + 0.2 * test::RandomNormal(3, 3, 32);
  const Matrix Q = test::RandomPsd(3, 2, 33);
  const auto a = Write("A.mtx", A);
  const auto e = Write("E.mtx", E);
  const auto q = Write("Q.mtx", Q);
  {
    const auto out = PathOf("Pc.mtx");
    const RunResult r = Run({"lyap", "continuous", a, q, "--e", e, "-o", out, "--json"});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_LT(RelErr(ReadMatrixMarket(out), ReferenceSolve(true, A, Q, &E)), 1e-12);
    EXPECT_TRUE(Contains(r.out, "\"generalized\": true")) << r.out;
  }
  {
    // Discrete generalized A P A' - E P E' + Q = 0 needs the eigenvalues of the pencil
    // (A, E) inside the unit circle: a small A does it.
    const Matrix Ad = 0.3 * test::RandomNormal(3, 3, 34);
    const auto ad = Write("Ad.mtx", Ad);
    const auto out = PathOf("Pd.mtx");
    const RunResult r = Run({"lyap", "discrete", ad, q, "--e", e, "-o", out});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_LT(RelErr(ReadMatrixMarket(out), ReferenceSolve(false, Ad, Q, &E)), 1e-12);
  }
}

TEST_F(CliTest, JsonSummary) {
  Matrix F, Q;
  StableContinuous3(&F, &Q);
  const auto out = PathOf("P.mtx");
  const RunResult r =
      Run({"lyap", "continuous", Write("F.mtx", F), Write("Q.mtx", Q), "-o", out, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  // With -o, stdout is exactly one JSON object.
  ASSERT_FALSE(r.out.empty());
  EXPECT_EQ(r.out.front(), '{');
  EXPECT_EQ(r.out.substr(r.out.size() - 2), "}\n");
  for (const char* key :
       {"n", "kind", "method", "relative_residual", "seconds", "iterations", "warnings", "status",
        "stable", "is_covariance", "refinement_steps", "sep_estimate", "rcond_estimate",
        "generalized", "message"}) {
    EXPECT_TRUE(Contains(r.out, std::string("\"") + key + "\": ")) << key << " in " << r.out;
  }
  EXPECT_TRUE(Contains(r.out, "\"n\": 3,")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"kind\": \"continuous\"")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"stable\": true")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"is_covariance\": true")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"generalized\": false")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"warnings\": []")) << r.out;
  EXPECT_FALSE(Contains(r.out, "nan")) << r.out;
  EXPECT_FALSE(Contains(r.out, "inf")) << r.out;
  // The reported residual is the contract's and small; check it against the file too.
  const double res = JsonNumber(r.out, "relative_residual");
  EXPECT_LT(res, 1e-14);
  const Matrix P = ReadMatrixMarket(out);
  const double mine = (F * P + P * F.transpose() + Q).norm() /
                      (2 * F.norm() * P.norm() + Q.norm());
  EXPECT_LT(mine, 1e-14);
  test::ExpectReportedTimeWithin(JsonNumber(r.out, "seconds"), r.seconds, "seconds");
}

TEST_F(CliTest, MatrixThenJsonOnStdout) {
  const RunResult r = Run({"lyap", "discrete", Write("A.mtx", Scalar(0.5)),
                           Write("Q.mtx", Scalar(3)), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const size_t brace = r.out.find('{');
  ASSERT_NE(brace, std::string::npos) << r.out;
  std::istringstream in(r.out.substr(0, brace));
  EXPECT_NEAR(ReadMatrixMarket(in, "stdout")(0, 0), 4.0, 1e-15);
  EXPECT_TRUE(Contains(r.out.substr(brace), "\"kind\": \"discrete\"")) << r.out;
  EXPECT_TRUE(Contains(r.out.substr(brace), "\"n\": 1,")) << r.out;
}

TEST_F(CliTest, FactorFromB) {
  const Matrix F = test::RandomStableContinuous(4, 41);
  const Matrix B = test::RandomNormal(4, 2, 42);
  const Matrix ref = ReferenceSolve(true, F, B * B.transpose());
  const auto z_path = PathOf("Z.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", F), "--b", Write("B.mtx", B),
                           "--factor", z_path, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const Matrix Z = ReadMatrixMarket(z_path);
  ASSERT_EQ(Z.rows(), 4);
  EXPECT_LT(RelErr(Z * Z.transpose(), ref), 1e-12);
  EXPECT_TRUE(Contains(r.out, "\"factor\": true")) << r.out;
  EXPECT_FALSE(Contains(r.out, "%%MatrixMarket")) << "the factor goes to its file only";
}

TEST_F(CliTest, FactorDiscrete) {
  const Matrix A = test::RandomStableDiscrete(3, 43, 0.6);
  const Matrix B = test::RandomNormal(3, 1, 44);
  const Matrix ref = ReferenceSolve(false, A, B * B.transpose());
  const auto z_path = PathOf("Z.mtx");
  const RunResult r = Run({"lyap", "discrete", Write("A.mtx", A), "--b", Write("B.mtx", B),
                           "--factor", z_path});
  ASSERT_EQ(r.code, 0) << r.err;
  const Matrix Z = ReadMatrixMarket(z_path);
  EXPECT_LT(RelErr(Z * Z.transpose(), ref), 1e-12);
}

TEST_F(CliTest, NonSymmetricQSolvedAsGivenWithWarning) {
  const Matrix F = test::RandomStableContinuous(3, 51);
  Matrix Q = test::RandomPsd(3, 3, 52);
  Q(0, 2) += 0.5;  // no longer symmetric
  const auto out = PathOf("P.mtx");
  const RunResult r =
      Run({"lyap", "continuous", Write("F.mtx", F), Write("Q.mtx", Q), "-o", out, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "warning: ")) << r.err;
  EXPECT_TRUE(Contains(r.err, "symmetric")) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"symmetric_q\": false")) << r.out;
  const Matrix P = ReadMatrixMarket(out);
  EXPECT_LT(RelErr(P, ReferenceSolve(true, F, Q)), 1e-12);
  EXPECT_GT(test::RelativeAsymmetry(P), 1e-6);  // solved exactly as given
}

TEST_F(CliTest, JsonEscapesStrings) {
  // The output path is echoed in the JSON: a quote and a backslash must be escaped.
  const auto out = PathOf("P\"q\\b.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", Scalar(-1)),
                           Write("Q.mtx", Scalar(1)), "-o", out, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out));
  EXPECT_TRUE(Contains(r.out, "P\\\"q\\\\b.mtx\"")) << r.out;
}

TEST_F(CliTest, ReportGoesToStderr) {
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", Scalar(-2)),
                           Write("Q.mtx", Scalar(1)), "-o", out, "--report"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GE(LineCount(r.err), 2) << r.err;  // FullReport() has several lines
  EXPECT_EQ(r.out, "");
  EXPECT_NEAR(ReadMatrixMarket(out)(0, 0), 0.25, 1e-15);
}

// ---------------------------------------------------------------- bad input (exit 2)

TEST_F(CliTest, MissingFile) {
  const auto out = PathOf("P.mtx");
  const auto missing = PathOf("nope.mtx");
  const RunResult r = Run({"lyap", "continuous", missing, Write("Q.mtx", Scalar(1)), "-o", out});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, missing)) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, MalformedFileNamesFileAndLine) {
  const auto bad = WriteText("Q.mtx", "%%MatrixMarket matrix array real general\n1 1\nabc\n");
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", Scalar(-1)), bad, "-o", out});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, bad + ":3")) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, GarbageAndEmptyFiles) {
  std::string garbage;
  for (int i = 0; i < 512; ++i) garbage.push_back(static_cast<char>((i * 37 + 11) % 256));
  const auto f = Write("F.mtx", Scalar(-1));
  for (const std::string& bad :
       {WriteText("garbage.mtx", garbage), WriteText("empty.mtx", ""),
        WriteText("short.mtx", "%%MatrixMarket matrix array real general\n2 2\n1\n")}) {
    SCOPED_TRACE(bad);
    const RunResult r = Run({"lyap", "continuous", f, bad});
    EXPECT_EQ(r.code, 2);
    ExpectOneErrorLine(r);
    EXPECT_TRUE(Contains(r.err, bad)) << r.err;
    EXPECT_EQ(r.out, "");
  }
}

TEST_F(CliTest, NonFiniteEntry) {
  const auto bad = WriteText("F.mtx", "%%MatrixMarket matrix array real general\n1 1\nnan\n");
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "continuous", bad, Write("Q.mtx", Scalar(1)), "-o", out});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, bad)) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, NonSquareA) {
  const auto a = Write("A.mtx", Matrix::Ones(2, 3));
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "continuous", a, Write("Q.mtx", Matrix::Identity(2, 2)),
                           "-o", out});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, a)) << r.err;
  EXPECT_TRUE(Contains(r.err, "2 x 3")) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, EmptyAAndExtraArgument) {
  {
    const auto a = WriteText("A.mtx", "%%MatrixMarket matrix array real general\n0 0\n");
    const RunResult r = Run({"lyap", "continuous", a, a});
    EXPECT_EQ(r.code, 2);
    ExpectOneErrorLine(r);
    EXPECT_TRUE(Contains(r.err, a)) << r.err;
  }
  {
    const auto f = Write("F.mtx", Scalar(-1));
    const RunResult r = Run({"lyap", "continuous", f, f, "surplus.mtx"});
    EXPECT_EQ(r.code, 2);
    ExpectOneErrorLine(r);
    EXPECT_TRUE(Contains(r.err, "surplus.mtx")) << r.err;
  }
}

TEST_F(CliTest, QSizeMismatch) {
  const auto q = Write("Q.mtx", Matrix::Identity(3, 3));
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "discrete", Write("A.mtx", 0.5 * Matrix::Identity(2, 2)), q,
                           "-o", out});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, q)) << r.err;
  EXPECT_TRUE(Contains(r.err, "3 x 3") && Contains(r.err, "2 x 2")) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, ESizeMismatch) {
  const auto e = Write("E.mtx", Matrix::Identity(3, 3));
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("A.mtx", -Matrix::Identity(2, 2)),
                           Write("Q.mtx", Matrix::Identity(2, 2)), "--e", e, "-o", out});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, e)) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, BRowsMismatch) {
  const auto b = Write("B.mtx", Matrix::Ones(3, 1));
  const auto z = PathOf("Z.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("A.mtx", -Matrix::Identity(2, 2)),
                           "--b", b, "--factor", z});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, b)) << r.err;
  EXPECT_FALSE(fs::exists(z));
}

TEST_F(CliTest, UnknownMethod) {
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", Scalar(-1)),
                           Write("Q.mtx", Scalar(1)), "--method", "magic", "-o", out});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, "magic")) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, UnknownKind) {
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "sideways", Write("F.mtx", Scalar(-1)),
                           Write("Q.mtx", Scalar(1)), "-o", out});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, "sideways")) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, UnknownOptionIsOneLine) {
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", Scalar(-1)),
                           Write("Q.mtx", Scalar(1)), "--frobnicate", "-o", out});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, "--frobnicate")) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, MissingArguments) {
  const auto f = Write("F.mtx", Scalar(-1));
  const auto q = Write("Q.mtx", Scalar(1));
  const std::vector<std::vector<std::string>> cases = {
      {"lyap"},                                  // no kind, no A
      {"lyap", "continuous"},                    // no A
      {"lyap", "continuous", f},                 // neither Q nor --b
      {"lyap", "continuous", f, q, "--method"},  // option without its value
      {"lyap", "continuous", f, q, "-o"},
      {"lyap", "continuous", f, q, "-o", ""},    // an empty name is not "standard output"
      {},                                        // no command
      {"frobnicate"},                            // unknown command
  };
  for (const auto& args : cases) {
    std::string joined;
    for (const auto& a : args) joined += a + " ";
    SCOPED_TRACE(joined);
    const RunResult r = Run(args);
    EXPECT_EQ(r.code, 2);
    ExpectOneErrorLine(r);
    EXPECT_EQ(r.out, "");
  }
}

TEST_F(CliTest, QAndBTogetherRefused) {
  const auto z = PathOf("Z.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", Scalar(-1)),
                           Write("Q.mtx", Scalar(1)), "--b", Write("B.mtx", Scalar(1)),
                           "--factor", z});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, "--b")) << r.err;
  EXPECT_FALSE(fs::exists(z));
}

TEST_F(CliTest, FactorOptionRules) {
  const auto f = Write("F.mtx", Scalar(-1));
  const auto b = Write("B.mtx", Scalar(1));
  const auto q = Write("Q.mtx", Scalar(1));
  const auto out = PathOf("P.mtx");
  const auto z = PathOf("Z.mtx");
  {  // --b without --factor
    const RunResult r = Run({"lyap", "continuous", f, "--b", b});
    EXPECT_EQ(r.code, 2);
    ExpectOneErrorLine(r);
    EXPECT_TRUE(Contains(r.err, "--factor")) << r.err;
  }
  {  // -o is not for factors
    const RunResult r = Run({"lyap", "continuous", f, "--b", b, "--factor", z, "-o", out});
    EXPECT_EQ(r.code, 2);
    ExpectOneErrorLine(r);
    EXPECT_TRUE(Contains(r.err, "-o")) << r.err;
  }
  {  // --factor without --b
    const RunResult r = Run({"lyap", "continuous", f, q, "--factor", z});
    EXPECT_EQ(r.code, 2);
    ExpectOneErrorLine(r);
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(z));
}

TEST_F(CliTest, OutputDirectoryMissing) {
  const auto out = PathOf("no_such_dir/P.mtx");
  const RunResult r = Run({"lyap", "continuous", Write("F.mtx", Scalar(-1)),
                           Write("Q.mtx", Scalar(1)), "-o", out});
  EXPECT_EQ(r.code, 2);
  ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, out)) << r.err;
}

// ---------------------------------------------------------------- help and version

TEST_F(CliTest, HelpAndVersion) {
  {
    const RunResult r = Run({"--help"});
    EXPECT_EQ(r.code, 0);
    EXPECT_TRUE(Contains(r.out, "lyap") && Contains(r.out, "show")) << r.out;
  }
  {
    const RunResult r = Run({"lyap", "--help"});
    EXPECT_EQ(r.code, 0);
    EXPECT_TRUE(Contains(r.out, "--method") && Contains(r.out, "--factor")) << r.out;
    for (const std::string& name : LyapunovMethodNames()) EXPECT_TRUE(Contains(r.out, name));
  }
  {
    const RunResult r = Run({"--version"});
    EXPECT_EQ(r.code, 0);
    EXPECT_EQ(r.out.rfind("covprop ", 0), 0u) << r.out;
    EXPECT_NE(r.out.find_first_of("0123456789"), std::string::npos) << r.out;
  }
}

// ---------------------------------------------------------------- show

TEST_F(CliTest, ShowCovariance) {
  // sigma = (2, 3, 1); rho_12 = 1.2 / 6 = 0.2, rho_13 = -1.8 / 2 = -0.9, rho_23 = 0.
  Matrix P(3, 3);
  P << 4, 1.2, -1.8, 1.2, 9, 0, -1.8, 0, 1;
  const RunResult r = Run({"show", Write("P.mtx", P)});
  ASSERT_EQ(r.code, 0) << r.err;
  const size_t sig = r.out.find("standard deviations");
  const size_t cor = r.out.find("strongest correlations");
  ASSERT_NE(sig, std::string::npos) << r.out;
  ASSERT_NE(cor, std::string::npos) << r.out;
  const std::string sigmas = r.out.substr(sig, cor - sig);
  EXPECT_TRUE(Contains(sigmas, "1  2\n") && Contains(sigmas, "2  3\n") &&
              Contains(sigmas, "3  1\n"))
      << sigmas;
  const std::string corr = r.out.substr(cor);
  const size_t strong = corr.find("1  3  ");
  const size_t weak = corr.find("1  2  ");
  ASSERT_NE(strong, std::string::npos) << corr;
  ASSERT_NE(weak, std::string::npos) << corr;
  EXPECT_LT(strong, weak) << "sorted by |rho|: " << corr;
  EXPECT_TRUE(Contains(corr, "-0.9\n") && Contains(corr, "0.2\n")) << corr;
  EXPECT_TRUE(Contains(r.out, "positive definite")) << r.out;
}

TEST_F(CliTest, ShowPrecisionAndNonCovariance) {
  Matrix P(2, 2);
  P << 3.14159265358979, 0, 0, -1;
  const RunResult r = Run({"show", Write("P.mtx", P), "--precision", "3"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "3.14")) << r.out;
  EXPECT_FALSE(Contains(r.out, "3.142")) << r.out;
  EXPECT_TRUE(Contains(r.out, "< 0")) << r.out;  // negative variance flagged
  EXPECT_TRUE(Contains(r.out, "not a covariance")) << r.out;
}

TEST_F(CliTest, ShowRectangular) {
  Matrix M(2, 3);
  M << 1, 2, 3, 4, 5, 6.5;
  const RunResult r = Run({"show", Write("M.mtx", M)});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "2 x 3")) << r.out;
  EXPECT_TRUE(Contains(r.out, "6.5")) << r.out;
  EXPECT_FALSE(Contains(r.out, "standard deviations")) << r.out;
}

TEST_F(CliTest, ShowBadInput) {
  const auto missing = PathOf("missing.mtx");
  {
    const RunResult r = Run({"show", missing});
    EXPECT_EQ(r.code, 2);
    ExpectOneErrorLine(r);
    EXPECT_TRUE(Contains(r.err, missing)) << r.err;
  }
  {
    const auto bad = WriteText("bad.mtx", "%%MatrixMarket matrix array real general\n1 1\ninf\n");
    const RunResult r = Run({"show", bad});
    EXPECT_EQ(r.code, 2);
    ExpectOneErrorLine(r);
    EXPECT_TRUE(Contains(r.err, bad)) << r.err;
  }
  for (const char* precision : {"0", "18", "abc"}) {
    SCOPED_TRACE(precision);
    const RunResult r = Run({"show", Write("P.mtx", Scalar(1)), "--precision", precision});
    EXPECT_EQ(r.code, 2);
    ExpectOneErrorLine(r);
  }
}

}  // namespace
}  // namespace covprop
