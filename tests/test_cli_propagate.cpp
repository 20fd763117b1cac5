// `covprop propagate` with the block-sparse kernel: same interface and output as
// docs/conventions.md
// fixes (dense P, JSON fields incl. seconds_per_step), the kernel that ran ("diagonal-tail",
// "block-sparse", "dense") and the detected partition reported, and the dense fallback for a Qd
// that is not exactly symmetric.

#include <gtest/gtest.h>

#include <string>

#include "cli_test_support.hpp"
#include "covprop/core/matrix_market.hpp"
#include "covprop/core/types.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using test::Contains;
using test::JsonNumber;
using test::RelErr;
using test::RunResult;

class CliPropagateTest : public test::CliFixture {};

// 9 dense navigation rows driven by 60 sensor states with diagonal dynamics (random constants
// and first-order Gauss-Markov states), the structure of the 69-state INS model.
void InsLike(Matrix* Phi, Matrix* Qd, Matrix* P0) {
  const Eigen::Index n = 69;
  *Phi = Matrix::Zero(n, n);
  Phi->topRows(9) = test::RandomNormal(9, n, 51) * 0.02;
  Phi->topLeftCorner(9, 9) += Matrix::Identity(9, 9) * 0.9;
  for (Eigen::Index i = 9; i < n; ++i) (*Phi)(i, i) = i % 2 ? 1.0 : 0.995;
  *Qd = Matrix::Zero(n, n);
  Qd->topLeftCorner(9, 9) = test::RandomPsd(9, 4, 52) * 1e-3;
  for (Eigen::Index i = 9; i < n; ++i) (*Qd)(i, i) = 1e-5;
  *P0 = test::RandomPsd(n, n, 53) * 0.01;
}

TEST_F(CliPropagateTest, BlockKernelGivesTheDenseResult) {
  Matrix Phi, Qd, P0;
  InsLike(&Phi, &Qd, &P0);
  const auto a = Write("Phi.mtx", Phi), q = Write("Qd.mtx", Qd), p0 = Write("P0.mtx", P0);
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"propagate", a, q, p0, "--steps", "40", "-o", out, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  Matrix ref = P0;
  for (int k = 0; k < 40; ++k) ref = Matrix(Phi * ref * Phi.transpose() + Qd);
  const Matrix P = ReadMatrixMarket(out);
  EXPECT_LT(RelErr(P, ref), 1e-13);
  EXPECT_TRUE(P == P.transpose());
  EXPECT_EQ(JsonNumber(r.out, "n"), 69);
  EXPECT_EQ(JsonNumber(r.out, "steps"), 40);
  EXPECT_EQ(JsonNumber(r.out, "iterations"), 40);
  EXPECT_EQ(JsonNumber(r.out, "relative_residual"), 0.0);
  const double seconds = JsonNumber(r.out, "seconds");
  test::ExpectReportedTimeWithin(seconds, r.seconds, "seconds");
  EXPECT_NEAR(JsonNumber(r.out, "seconds_per_step") * 40, seconds, 1e-12 * (1 + seconds));
  EXPECT_TRUE(Contains(r.out, "\"kind\": \"propagate\""));
  // 9 dense rows of 69 (<= n / 4), the rest diagonal: the head/diagonal-tail kernel ran.
  EXPECT_TRUE(Contains(r.out, "\"kernel\": \"diagonal-tail\"")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"method\": \"recursion\"")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"block_sizes\": [9, 60]")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"warnings\": []"));
}

TEST_F(CliPropagateTest, ManyDenseRowsRunTheBlockKernel) {
  Matrix Phi, Qd, P0;
  InsLike(&Phi, &Qd, &P0);
  // 20 dense rows of 69 (> n / 4): the general block kernel, still far below the dense flops.
  Phi.middleRows(9, 11) = test::RandomNormal(11, 69, 54) * 0.01;
  const auto a = Write("Phi.mtx", Phi), q = Write("Qd.mtx", Qd), p0 = Write("P0.mtx", P0);
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"propagate", a, q, p0, "--steps", "10", "-o", out, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"kernel\": \"block-sparse\"")) << r.out;
  EXPECT_TRUE(Contains(r.out, "\"block_sizes\": [20, 49]")) << r.out;
  Matrix ref = P0;
  for (int k = 0; k < 10; ++k) ref = Matrix(Phi * ref * Phi.transpose() + Qd);
  EXPECT_LT(RelErr(ReadMatrixMarket(out), ref), 1e-13);
}

TEST_F(CliPropagateTest, StdoutOutputIsTheSameMatrix) {
  Matrix Phi, Qd, P0;
  InsLike(&Phi, &Qd, &P0);
  const auto a = Write("Phi.mtx", Phi), q = Write("Qd.mtx", Qd), p0 = Write("P0.mtx", P0);
  const auto out = PathOf("P.mtx");
  ASSERT_EQ(Run({"propagate", a, q, p0, "--steps", "7", "-o", out}).code, 0);
  const RunResult s = Run({"propagate", a, q, p0, "--steps", "7"});
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_EQ(s.out, test::ReadText(out));
}

TEST_F(CliPropagateTest, AsymmetricQdFallsBackToDenseWithWarning) {
  Matrix Phi, Qd, P0;
  InsLike(&Phi, &Qd, &P0);
  Qd(0, 1) += 1e-6;  // not symmetric: applied as given
  const auto a = Write("Phi.mtx", Phi), q = Write("Qd.mtx", Qd), p0 = Write("P0.mtx", P0);
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"propagate", a, q, p0, "--steps", "5", "-o", out, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "not symmetric")) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"kernel\": \"dense\"")) << r.out;
  Matrix ref = P0;
  for (int k = 0; k < 5; ++k) ref = Matrix(Phi * ref * Phi.transpose() + Qd);
  EXPECT_LT(RelErr(ReadMatrixMarket(out), ref), 1e-13);
}

TEST_F(CliPropagateTest, OverflowOfTheBlockKernelExitsOne) {
  Matrix Phi, Qd, P0;
  InsLike(&Phi, &Qd, &P0);
  Phi(20, 20) = 1e30;  // one exploding sensor state
  const auto a = Write("Phi.mtx", Phi), q = Write("Qd.mtx", Qd), p0 = Write("P0.mtx", P0);
  const auto out = PathOf("P.mtx");
  const RunResult r = Run({"propagate", a, q, p0, "--steps", "100", "-o", out, "--json"});
  EXPECT_EQ(r.code, 1);
  test::ExpectOneErrorLine(r);
  EXPECT_TRUE(Contains(r.err, "non-finite")) << r.err;
  EXPECT_TRUE(Contains(r.out, "\"status\": \"overflow\"")) << r.out;
  EXPECT_FALSE(Exists(out));
}

}  // namespace
}  // namespace covprop
