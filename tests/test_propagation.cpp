// Tests of Propagate(): equality with a direct loop, convergence to the Stein steady state
// of LyapunovSolver, exact symmetry, steps = 0, overflow and bad input; kernel choice
// (PropagationOptions: auto, dense, block-sparse), the kernel reported (PropagationMethod) and
// the block-sparse path against the dense; PropagationOptions::IsValid.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "covprop/solvers/propagation.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

double RelErr(const Matrix& x, const Matrix& ref) { return (x - ref).norm() / ref.norm(); }

TEST(Propagation, EqualsDirectLoop) {
  const Matrix Phi = test::RandomNormal(5, 5, 1) * 0.5;
  const Matrix Qd = test::RandomPsd(5, 3, 2);
  const Matrix P0 = test::RandomPsd(5, 5, 3);
  Matrix ref = P0;
  for (int k = 0; k < 7; ++k) ref = Matrix(Phi * ref * Phi.transpose() + Qd);
  Matrix P = P0;
  const auto t0 = std::chrono::steady_clock::now();
  const auto s = Propagate(Phi, Qd, &P, 7);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_EQ(s.steps, 7);
  EXPECT_TRUE(s.symmetric);
  EXPECT_TRUE(s.warnings.empty());
  EXPECT_LT(RelErr(P, ref), 1e-13);
  EXPECT_TRUE(P == P.transpose());
  EXPECT_EQ(s.relative_asymmetry, 0.0);
  EXPECT_TRUE(s.seconds >= 0.0 && s.seconds <= wall) << s.seconds << " s of " << wall << " s";
  EXPECT_NEAR(s.seconds_per_step * 7, s.seconds, 1e-12);
}

TEST(Propagation, ScalarClosedForm) {
  // p_k = a^2k p0 + q (1 - a^2k) / (1 - a^2).
  const double a = 0.8, q = 0.5, p0 = 3.0;
  Matrix P = Matrix::Constant(1, 1, p0);
  Propagate(Matrix::Constant(1, 1, a), Matrix::Constant(1, 1, q), &P, 10);
  const double a2k = std::pow(a * a, 10);
  EXPECT_NEAR(P(0, 0), a2k * p0 + q * (1 - a2k) / (1 - a * a), 1e-14);
}

TEST(Propagation, ConvergesToSteinSteadyState) {
  const Matrix Phi = test::RandomStableDiscrete(6, 5, 0.9);
  const Matrix Qd = test::RandomPsd(6, 2, 6);
  Matrix Pss;
  ASSERT_EQ(SolveLyapunov(EquationKind::kDiscrete, Phi, Qd, &Pss).status, Status::kSuccess);
  Matrix P = Matrix::Zero(6, 6);
  const auto s = Propagate(Phi, Qd, &P, 2000);
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_LT(RelErr(P, Pss), 1e-12);
  EXPECT_TRUE(P == P.transpose());
  EXPECT_LT(RelativeResidual(EquationKind::kDiscrete, Phi, Qd, P), 1e-14);
}

TEST(Propagation, ZeroStepsReturnsP0) {
  const Matrix P0 = test::RandomNormal(3, 3, 9);  // need not be symmetric
  Matrix P = P0;
  const auto s = Propagate(test::RandomNormal(3, 3, 10), test::RandomPsd(3, 3, 11), &P, 0);
  EXPECT_EQ(s.status, Status::kSuccess);
  EXPECT_EQ(s.steps, 0);
  EXPECT_EQ(s.seconds_per_step, 0.0);
  EXPECT_TRUE(P == P0);
}

TEST(Propagation, NonSymmetricInputIsAppliedAsGivenWithWarning) {
  const Matrix Phi = test::RandomNormal(3, 3, 12) * 0.5;
  const Matrix Qd = test::RandomNormal(3, 3, 13);
  const Matrix P0 = test::RandomPsd(3, 3, 14);
  Matrix ref = P0;
  for (int k = 0; k < 3; ++k) ref = Matrix(Phi * ref * Phi.transpose() + Qd);
  Matrix P = P0;
  const auto s = Propagate(Phi, Qd, &P, 3);
  EXPECT_FALSE(s.symmetric);
  EXPECT_EQ(s.warnings.size(), 1u);
  EXPECT_LT(RelErr(P, ref), 1e-14);
  EXPECT_GT(s.relative_asymmetry, 1e-3);
}

TEST(Propagation, OverflowStopsWithLastFiniteIterate) {
  const Matrix Phi = Matrix::Identity(2, 2) * 10.0;
  Matrix P = Matrix::Identity(2, 2);
  const auto s = Propagate(Phi, Matrix::Identity(2, 2), &P, 1000);
  EXPECT_EQ(s.status, Status::kOverflow);
  EXPECT_GT(s.steps, 100);
  EXPECT_LT(s.steps, 1000);
  EXPECT_FALSE(s.message.empty());
  EXPECT_TRUE(P.allFinite());
  EXPECT_GT(P(0, 0), 1e300);
}

TEST(Propagation, BadInputThrows) {
  const Matrix I = Matrix::Identity(2, 2);
  Matrix P = I;
  EXPECT_THROW(Propagate(I, I, nullptr, 1), std::invalid_argument);
  EXPECT_THROW(Propagate(Matrix::Zero(2, 3), I, &P, 1), std::invalid_argument);
  EXPECT_THROW(Propagate(Matrix(0, 0), Matrix(0, 0), &P, 1), std::invalid_argument);
  EXPECT_THROW(Propagate(I, Matrix::Identity(3, 3), &P, 1), std::invalid_argument);
  Matrix P3 = Matrix::Identity(3, 3);
  EXPECT_THROW(Propagate(I, I, &P3, 1), std::invalid_argument);
  EXPECT_THROW(Propagate(I, I, &P, -1), std::invalid_argument);
  Matrix bad = I;
  bad(0, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(Propagate(bad, I, &P, 1), std::invalid_argument);
  EXPECT_THROW(Propagate(I, bad, &P, 1), std::invalid_argument);
  EXPECT_THROW(Propagate(I, I, &bad, 1), std::invalid_argument);
  EXPECT_TRUE(P == I);  // untouched by the rejected calls
}

// An INS-like structure: 6 dense leading rows, 40 diagonal trailing states.
void Structured(Matrix* Phi, Matrix* Qd, Matrix* P0) {
  const Eigen::Index n = 46;
  *Phi = Matrix::Zero(n, n);
  Phi->topRows(6) = test::RandomNormal(6, n, 61) * 0.03;
  Phi->topLeftCorner(6, 6) += Matrix::Identity(6, 6) * 0.9;
  for (Eigen::Index i = 6; i < n; ++i) (*Phi)(i, i) = i % 2 ? 1.0 : 0.97;
  *Qd = test::RandomPsd(n, 3, 62);
  *P0 = test::RandomPsd(n, n, 63);
}

TEST(PropagationOptions, AutoPicksBlockSparseOnStructuredPhi) {
  Matrix Phi, Qd, P0;
  Structured(&Phi, &Qd, &P0);
  Matrix P = P0, ref = P0;
  const PropagationSummary s = Propagate(Phi, Qd, &P, 30);
  for (int k = 0; k < 30; ++k) ref = Matrix(Phi * ref * Phi.transpose() + Qd);
  // 6 dense rows of 46 (<= n / 4), the rest diagonal: the head/diagonal-tail form ran.
  EXPECT_EQ(s.method, PropagationMethod::kDiagonalTail);
  EXPECT_EQ(s.block_sizes, (std::vector<Eigen::Index>{6, 40}));
  EXPECT_EQ(s.status, Status::kSuccess);
  EXPECT_EQ(s.steps, 30);
  EXPECT_TRUE(s.symmetric);
  EXPECT_EQ(s.relative_asymmetry, 0.0);
  EXPECT_LT(RelErr(P, ref), 1e-14);
  EXPECT_TRUE(P == P.transpose());
  // Forced dense: same numbers to rounding, reported as dense.
  Matrix Pd = P0;
  PropagationOptions dense;
  dense.method = PropagationMethod::kDense;
  EXPECT_EQ(Propagate(Phi, Qd, &Pd, 30, dense).method, PropagationMethod::kDense);
  EXPECT_LT(RelErr(Pd, ref), 1e-14);
  // A dense Phi stays on the dense kernel under auto.
  Matrix Pa = P0;
  EXPECT_EQ(Propagate(test::RandomStableDiscrete(46, 64), Qd, &Pa, 2).method,
            PropagationMethod::kDense);
  // 12 dense rows of 46 (> n / 4): the general block kernel, reported as block-sparse.
  Matrix Phi12 = Phi;
  Phi12.middleRows(6, 6) = test::RandomNormal(6, 46, 65) * 0.01;
  Matrix Pb = P0, refb = P0;
  const PropagationSummary b = Propagate(Phi12, Qd, &Pb, 5);
  for (int k = 0; k < 5; ++k) refb = Matrix(Phi12 * refb * Phi12.transpose() + Qd);
  EXPECT_EQ(b.method, PropagationMethod::kBlockSparse);
  EXPECT_EQ(b.block_sizes, (std::vector<Eigen::Index>{12, 34}));
  EXPECT_LT(RelErr(Pb, refb), 1e-14);
}

TEST(PropagationOptions, ForcedBlockSparseAndGivenPartition) {
  Matrix Phi, Qd, P0;
  Structured(&Phi, &Qd, &P0);
  PropagationOptions opt;
  opt.method = PropagationMethod::kBlockSparse;
  opt.block_sizes = {3, 3, 20, 20};
  opt.num_threads = 1;
  Matrix P = P0;
  const PropagationSummary s = Propagate(Phi, Qd, &P, 10, opt);
  EXPECT_EQ(s.method, PropagationMethod::kDiagonalTail);  // forced block-sparse, same structure
  EXPECT_EQ(s.block_sizes, opt.block_sizes);
  Matrix ref = P0;
  for (int k = 0; k < 10; ++k) ref = Matrix(Phi * ref * Phi.transpose() + Qd);
  EXPECT_LT(RelErr(P, ref), 1e-14);
  // Bad partition and asymmetric input under kBlockSparse are refused; P untouched.
  opt.block_sizes = {3, 3};
  Matrix Q = P0;
  EXPECT_THROW(Propagate(Phi, Qd, &Q, 1, opt), std::invalid_argument);
  opt.block_sizes = {46};
  Matrix asym = Qd;
  asym(0, 1) += 1.0;
  EXPECT_THROW(Propagate(Phi, asym, &Q, 1, opt), std::invalid_argument);
  EXPECT_TRUE(Q == P0);
  EXPECT_STREQ(ToString(PropagationMethod::kBlockSparse), "block-sparse");
}

TEST(PropagationOptions, BlockSparseOverflowKeepsLastFiniteIterate) {
  Matrix Phi, Qd, P0;
  Structured(&Phi, &Qd, &P0);
  Phi(30, 30) = 1e120;
  Matrix P = P0;
  const PropagationSummary s = Propagate(Phi, Qd, &P, 50);
  EXPECT_EQ(s.method, PropagationMethod::kDiagonalTail);
  EXPECT_EQ(s.status, Status::kOverflow);
  EXPECT_LT(s.steps, 50);
  EXPECT_TRUE(P.allFinite());
  EXPECT_NE(s.message.find("non-finite"), std::string::npos);
}

TEST(PropagationMethod, NamesRoundTrip) {
  const std::vector<std::string> names = PropagationMethodNames();
  EXPECT_EQ(names, (std::vector<std::string>{"auto", "dense", "block-sparse", "diagonal-tail",
                                             "square-root"}));
  for (const std::string& name : names) {
    PropagationMethod m = PropagationMethod::kAuto;
    ASSERT_TRUE(FromString(name, &m)) << name;
    EXPECT_EQ(ToString(m), name);
  }
  PropagationMethod m = PropagationMethod::kDense;
  EXPECT_FALSE(FromString("block_sparse", &m));
  EXPECT_FALSE(FromString("", &m));
  EXPECT_EQ(m, PropagationMethod::kDense);  // unchanged on failure
}

// Expects IsValid false with a reason containing `field`, and Propagate() to throw InputError
// "PropagationOptions: <that reason>".
void ExpectInvalid(const PropagationOptions& options, const std::string& field) {
  std::string why;
  EXPECT_FALSE(options.IsValid(&why)) << field;
  EXPECT_NE(why.find(field), std::string::npos) << why;
  EXPECT_FALSE(options.IsValid(nullptr));
  const Matrix I = Matrix::Identity(4, 4);
  Matrix P = I;
  try {
    (void)Propagate(I, I, &P, 1, options);
    ADD_FAILURE() << "no exception for " << field;
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "PropagationOptions: " + why);
  }
  EXPECT_TRUE(P == I);
}

TEST(PropagationOptions, IsValid) {
  std::string why = "unchanged";
  EXPECT_TRUE(PropagationOptions{}.IsValid(&why));
  EXPECT_EQ(why, "unchanged");
  PropagationOptions reported;
  reported.method = PropagationMethod::kSquareRoot;
  ExpectInvalid(reported, "method");
  reported.method = PropagationMethod::kDiagonalTail;
  ExpectInvalid(reported, "method");
  PropagationOptions negative;
  negative.block_sizes = {2, -1, 3};
  ExpectInvalid(negative, "block_sizes[1]");
  negative.method = PropagationMethod::kDense;  // checked whatever the kernel
  ExpectInvalid(negative, "block_sizes[1]");
  PropagationOptions threads;
  threads.num_threads = -1;
  ExpectInvalid(threads, "num_threads");
}

}  // namespace
}  // namespace covprop
