// Tests of the iterative dense methods (solvers/src/iterative.cpp): Smith, doubling, Cayley
// transform + Smith/doubling, Newton sign function. Accuracy is checked against the equation
// itself (relative residual as in docs/conventions.md), an independent Kronecker-product solve, and
// closed forms; failure paths against their documented messages.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <string>

#include "covprop/solvers/internal/iterative.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using internal::CayleyContinuous;
using internal::DoublingStein;
using internal::IterationResult;
using internal::SignContinuous;
using internal::SmithStein;
using test::RandomNormal;
using test::RandomPsd;
using test::RandomStableContinuous;
using test::RandomStableDiscrete;
using test::RelativeAsymmetry;
using test::RelativeMinEigenvalue;

constexpr double kTol = 1e-15;  // what LyapunovOptions uses by default
constexpr double kResidualBound = 1e-13;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double ContinuousResidual(const Matrix& F, const Matrix& P, const Matrix& Q) {
  const double scale = 2.0 * F.norm() * P.norm() + Q.norm();
  return scale > 0 ? (F * P + P * F.transpose() + Q).norm() / scale : 0.0;
}

double DiscreteResidual(const Matrix& A, const Matrix& P, const Matrix& Q) {
  const double scale = A.squaredNorm() * P.norm() + P.norm() + Q.norm();
  return scale > 0 ? (A * P * A.transpose() - P + Q).norm() / scale : 0.0;
}

/// Kronecker product X (x) Y.
Matrix Kron(const Matrix& X, const Matrix& Y) {
  Matrix K(X.rows() * Y.rows(), X.cols() * Y.cols());
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    for (Eigen::Index j = 0; j < X.cols(); ++j)
      K.block(i * Y.rows(), j * Y.cols(), Y.rows(), Y.cols()) = X(i, j) * Y;
  return K;
}

Matrix Unvec(const Vector& v, Eigen::Index n) { return Eigen::Map<const Matrix>(v.data(), n, n); }

/// Reference: (I (x) F + F (x) I) vec(P) = -vec(Q), solved with full pivoting.
Matrix KroneckerContinuous(const Matrix& F, const Matrix& Q) {
  const Eigen::Index n = F.rows();
  const Matrix I = Matrix::Identity(n, n);
  const Matrix K = Kron(I, F) + Kron(F, I);
  const Vector q = -Eigen::Map<const Vector>(Q.data(), n * n);
  return Unvec(Eigen::FullPivLU<Matrix>(K).solve(q), n);
}

/// Reference: (I - A (x) A) vec(P) = vec(Q).
Matrix KroneckerDiscrete(const Matrix& A, const Matrix& Q) {
  const Eigen::Index n = A.rows();
  const Matrix K = Matrix::Identity(n * n, n * n) - Kron(A, A);
  const Vector q = Eigen::Map<const Vector>(Q.data(), n * n);
  return Unvec(Eigen::FullPivLU<Matrix>(K).solve(q), n);
}

double RelativeDifference(const Matrix& X, const Matrix& Y) { return (X - Y).norm() / Y.norm(); }

enum class Method { kSmith, kDoubling, kCayleySmith, kCayleyDoubling, kCayleyEigen, kSign };

bool IsDiscrete(Method m) { return m == Method::kSmith || m == Method::kDoubling; }

const char* Name(Method m) {
  switch (m) {
    case Method::kSmith: return "Smith";
    case Method::kDoubling: return "Doubling";
    case Method::kCayleySmith: return "CayleySmith";
    case Method::kCayleyDoubling: return "CayleyDoubling";
    case Method::kCayleyEigen: return "CayleyEigen";
    case Method::kSign: return "Sign";
  }
  return "?";
}

/// Runs a method with its usual cap (Smith: many steps; the others: 100).
IterationResult SolveWith(Method m, const Matrix& A, const Matrix& Q, Matrix* P,
                          int max_it = -1, double tol = kTol) {
  const bool smith = m == Method::kSmith || m == Method::kCayleySmith;
  if (max_it < 0) max_it = smith ? 100000 : 100;
  switch (m) {
    case Method::kSmith: return SmithStein(A, Q, tol, max_it, P);
    case Method::kDoubling: return DoublingStein(A, Q, tol, max_it, P);
    case Method::kCayleySmith: return CayleyContinuous(A, Q, 0.0, false, tol, max_it, P);
    case Method::kCayleyDoubling: return CayleyContinuous(A, Q, 0.0, true, tol, max_it, P);
    case Method::kCayleyEigen: {
      const ComplexVector eig = A.eigenvalues();
      return CayleyContinuous(A, Q, 0.0, true, tol, max_it, P, &eig);
    }
    case Method::kSign: return SignContinuous(A, Q, tol, max_it, P);
  }
  return {};
}

double Residual(Method m, const Matrix& A, const Matrix& P, const Matrix& Q) {
  return IsDiscrete(m) ? DiscreteResidual(A, P, Q) : ContinuousResidual(A, P, Q);
}

Matrix Reference(Method m, const Matrix& A, const Matrix& Q) {
  return IsDiscrete(m) ? KroneckerDiscrete(A, Q) : KroneckerContinuous(A, Q);
}

Matrix RandomStable(Method m, Eigen::Index n, unsigned seed) {
  return IsDiscrete(m) ? RandomStableDiscrete(n, seed, 0.8) : RandomStableContinuous(n, seed);
}

// ---------------------------------------------------------------------------------------------
// Random problems of every size, every method.

/// One problem of size n: symmetric PSD Q (exactly symmetric) and, for n >= 30, the same B B^T
/// unsymmetrized; the Kronecker reference for n <= 12.
void CheckPsdProblem(Method m, int n) {
  SCOPED_TRACE(std::string(Name(m)) + " n = " + std::to_string(n));
  const unsigned seed = 1000u + static_cast<unsigned>(n);
  const Matrix A = RandomStable(m, n, seed);
  // Rank-deficient for n > 1. B B^T from a blocked product is symmetric only to rounding;
  // symmetrized, it is exactly symmetric, which the methods detect and preserve.
  const Matrix B = RandomPsd(n, std::max(1, n / 2), seed + 7);
  const Matrix Q = 0.5 * (B + B.transpose());
  Matrix P;
  const IterationResult r = SolveWith(m, A, Q, &P);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_TRUE(r.message.empty());
  // n = 1 with the optimal shift gives A_c = 0 exactly: doubling may then stop at 0 steps.
  EXPECT_GE(r.iterations, n > 1 ? 1 : 0);
  ASSERT_EQ(P.rows(), n);
  ASSERT_EQ(P.cols(), n);
  EXPECT_LE(Residual(m, A, P, Q), kResidualBound);
  EXPECT_EQ(RelativeAsymmetry(P), 0.0);  // symmetric Q: products mirrored from one triangle
  EXPECT_GE(RelativeMinEigenvalue(P), -1e-12);
  if (n <= 12) {
    EXPECT_LE(RelativeDifference(P, Reference(m, A, Q)), 1e-12);
  }
  if (n >= 30) {  // B B^T as computed (symmetric to rounding only): P symmetric to rounding
    Matrix P_raw;
    const IterationResult raw = SolveWith(m, A, B, &P_raw);
    ASSERT_TRUE(raw.converged) << raw.message;
    EXPECT_LE(Residual(m, A, P_raw, B), kResidualBound);
    EXPECT_LE(RelativeAsymmetry(P_raw), 1e-14);
    EXPECT_LE(RelativeDifference(P_raw, P), 1e-13);
  }
}

/// A general (non-symmetric) Q is solved as given.
void CheckNonSymmetricProblem(Method m, int n) {
  SCOPED_TRACE(std::string(Name(m)) + " n = " + std::to_string(n));
  const unsigned seed = 2000u + static_cast<unsigned>(n);
  const Matrix A = RandomStable(m, n, seed);
  const Matrix Q = RandomNormal(n, n, seed + 3);
  Matrix P;
  const IterationResult r = SolveWith(m, A, Q, &P);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_LE(Residual(m, A, P, Q), kResidualBound);
  if (n > 1) {
    EXPECT_GT(RelativeAsymmetry(P), 1e-3);  // not symmetrized
  }
  if (n <= 12) {
    EXPECT_LE(RelativeDifference(P, Reference(m, A, Q)), 1e-12);
  }
}

class RandomProblem : public ::testing::TestWithParam<Method> {};

TEST_P(RandomProblem, PsdRightHandSide) {
  for (int n : {1, 2, 5, 30, 100}) CheckPsdProblem(GetParam(), n);
}

TEST_P(RandomProblem, NonSymmetricRightHandSide) {
  for (int n : {1, 2, 5, 30}) CheckNonSymmetricProblem(GetParam(), n);
}

INSTANTIATE_TEST_SUITE_P(AllMethods, RandomProblem,
                         ::testing::Values(Method::kSmith, Method::kDoubling,
                                           Method::kCayleySmith, Method::kCayleyDoubling,
                                           Method::kCayleyEigen, Method::kSign),
                         [](const ::testing::TestParamInfo<Method>& info) {
                           return std::string(Name(info.param));
                         });

// ---------------------------------------------------------------------------------------------
// Closed forms.

TEST(IterativeClosedForm, ScalarContinuous) {
  // -a P - P a + q = 0  =>  P = q / (2a).
  const double a = 0.7;
  const double q = 2.3;
  const Matrix F = Matrix::Constant(1, 1, -a);
  const Matrix Q = Matrix::Constant(1, 1, q);
  for (Method m : {Method::kCayleySmith, Method::kCayleyDoubling, Method::kCayleyEigen,
                   Method::kSign}) {
    Matrix P;
    const IterationResult r = SolveWith(m, F, Q, &P);
    ASSERT_TRUE(r.converged) << Name(m) << ": " << r.message;
    EXPECT_NEAR(P(0, 0), q / (2 * a), 1e-14 * q / (2 * a)) << Name(m);
  }
}

TEST(IterativeClosedForm, ScalarDiscrete) {
  // P = a^2 P + q  =>  P = q / (1 - a^2).
  const double a = 0.6;
  const double q = 1.7;
  const Matrix A = Matrix::Constant(1, 1, a);
  const Matrix Q = Matrix::Constant(1, 1, q);
  for (Method m : {Method::kSmith, Method::kDoubling}) {
    Matrix P;
    const IterationResult r = SolveWith(m, A, Q, &P);
    ASSERT_TRUE(r.converged) << Name(m) << ": " << r.message;
    EXPECT_NEAR(P(0, 0), q / (1 - a * a), 1e-14 * q / (1 - a * a)) << Name(m);
  }
}

TEST(IterativeClosedForm, HarmonicResonatorExample49) {
  // Seed Example 4.9 (checked in docs/references.md#corrections): F = [0 1; -(w^2 + 1/tau^2)
  // -2/tau], Q = diag(0, q),
  // P = q tau / (4 (w^2 + 1/tau^2)) diag(1, w^2 + 1/tau^2).
  const double w = 2.0;
  const double tau = 5.0;
  const double q = 0.3;
  const double s = w * w + 1.0 / (tau * tau);
  Matrix F(2, 2);
  F << 0.0, 1.0, -s, -2.0 / tau;
  Matrix Q = Matrix::Zero(2, 2);
  Q(1, 1) = q;
  Matrix expected = Matrix::Zero(2, 2);
  expected(0, 0) = q * tau / (4.0 * s);
  expected(1, 1) = q * tau / 4.0;
  for (Method m : {Method::kCayleySmith, Method::kCayleyDoubling, Method::kCayleyEigen,
                   Method::kSign}) {
    Matrix P;
    const IterationResult r = SolveWith(m, F, Q, &P);
    ASSERT_TRUE(r.converged) << Name(m) << ": " << r.message;
    EXPECT_LE((P - expected).norm(), 1e-13 * expected.norm()) << Name(m);
  }
}

TEST(IterativeClosedForm, ZeroRightHandSideGivesZero) {
  const Matrix F = RandomStableContinuous(4, 5);
  const Matrix A = RandomStableDiscrete(4, 5);
  const Matrix Q = Matrix::Zero(4, 4);
  for (Method m : {Method::kSmith, Method::kDoubling, Method::kCayleySmith,
                   Method::kCayleyDoubling, Method::kSign}) {
    Matrix P;
    const IterationResult r = SolveWith(m, IsDiscrete(m) ? A : F, Q, &P);
    ASSERT_TRUE(r.converged) << Name(m) << ": " << r.message;
    EXPECT_EQ(P.norm(), 0.0) << Name(m);
  }
}

// ---------------------------------------------------------------------------------------------
// Iteration caps and counts.

TEST(IterativeCaps, TwoIterationsAreRespected) {
  const int n = 30;
  const Matrix F = RandomStableContinuous(n, 31);
  const Matrix A = RandomStableDiscrete(n, 31);
  const Matrix Q = RandomPsd(n, 3, 32);
  for (Method m : {Method::kSmith, Method::kDoubling, Method::kCayleySmith,
                   Method::kCayleyDoubling, Method::kCayleyEigen, Method::kSign}) {
    Matrix P;
    const IterationResult r = SolveWith(m, IsDiscrete(m) ? A : F, Q, &P, 2);
    EXPECT_FALSE(r.converged) << Name(m);
    EXPECT_EQ(r.iterations, 2) << Name(m);
    EXPECT_NE(r.message.find("no convergence after 2 iterations"), std::string::npos)
        << Name(m) << ": " << r.message;
  }
  Matrix P;
  EXPECT_EQ(SmithStein(A, Q, kTol, 2, &P).message,
            "Smith: no convergence after 2 iterations (spectral radius too close to 1?)");
}

TEST(IterativeCaps, ZeroIterationsIsNotConverged) {
  const Matrix A = RandomStableDiscrete(3, 41);
  const Matrix Q = RandomPsd(3, 3, 42);
  Matrix P;
  const IterationResult r = SmithStein(A, Q, kTol, 0, &P);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_EQ(P, Q);  // the starting iterate
}

TEST(IterativeCaps, UnitSpectralRadiusHitsTheCap) {
  // A = I: P_k = (k + 1) Q never converges; Smith must stop at its cap, not loop.
  const Matrix A = Matrix::Identity(3, 3);
  const Matrix Q = RandomPsd(3, 3, 43);
  Matrix P;
  const IterationResult r = SmithStein(A, Q, kTol, 500, &P);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 500);
  EXPECT_NE(r.message.find("no convergence after 500"), std::string::npos) << r.message;
  EXPECT_LE(RelativeDifference(P, 501.0 * Q), 1e-13);
}

TEST(IterativeCounts, DoublingNeedsFarFewerStepsThanSmith) {
  const int n = 30;
  const Matrix A = RandomStableDiscrete(n, 51, 0.8);
  const Matrix Q = RandomPsd(n, n, 52);
  Matrix P_smith;
  Matrix P_doubling;
  const IterationResult smith = SmithStein(A, Q, kTol, 100000, &P_smith);
  const IterationResult doubling = DoublingStein(A, Q, kTol, 100, &P_doubling);
  ASSERT_TRUE(smith.converged) << smith.message;
  ASSERT_TRUE(doubling.converged) << doubling.message;
  // Error ~ 0.8^(2k) (Smith) vs 0.8^(2^(k+1)) (doubling): about 80 vs 8 steps.
  EXPECT_GE(smith.iterations, 40);
  EXPECT_LE(smith.iterations, 400);
  EXPECT_LE(doubling.iterations, 10);
  EXPECT_GE(smith.iterations, 5 * doubling.iterations);
  EXPECT_LE(RelativeDifference(P_smith, P_doubling), 1e-13);

  const Matrix F = RandomStableContinuous(n, 53);
  Matrix P_sign;
  const IterationResult sign = SignContinuous(F, Q, kTol, 100, &P_sign);
  ASSERT_TRUE(sign.converged) << sign.message;
  EXPECT_LE(sign.iterations, 15);  // quadratic convergence with determinant scaling
}

TEST(IterativeCounts, ZeroToleranceStillStops) {
  // tol = 0 cannot be met by rounding-level changes: Smith stops at its rounding floor,
  // doubling once ||A_k||^2 underflows, the sign function at 4 n eps.
  const int n = 30;
  const Matrix A = RandomStableDiscrete(n, 61);
  const Matrix F = RandomStableContinuous(n, 61);
  const Matrix Q = RandomPsd(n, n, 62);
  Matrix P;
  IterationResult r = SmithStein(A, Q, 0.0, 100000, &P);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_LT(r.iterations, 1000);  // 0.8^(2k) reaches rounding level after ~80-100 steps
  // The floor is a change of 16 eps (1 + ||A||_F^2) ||P||: a relative residual <= 16 eps.
  EXPECT_LE(DiscreteResidual(A, P, Q), 16 * std::numeric_limits<double>::epsilon());
  r = DoublingStein(A, Q, 0.0, 100, &P);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_LE(DiscreteResidual(A, P, Q), kResidualBound);
  r = SignContinuous(F, Q, 0.0, 100, &P);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_LE(ContinuousResidual(F, P, Q), kResidualBound);
}

// ---------------------------------------------------------------------------------------------
// Unstable input.

TEST(IterativeUnstable, SteinWithEigenvaluesOutsideTheUnitCircle) {
  const Matrix A = RandomStableDiscrete(6, 71, 1.2);
  const Matrix Q = RandomPsd(6, 6, 72);
  for (Method m : {Method::kSmith, Method::kDoubling}) {
    Matrix P;
    const IterationResult r = SolveWith(m, A, Q, &P);
    EXPECT_FALSE(r.converged) << Name(m);
    EXPECT_NE(r.message.find("diverges"), std::string::npos) << Name(m) << ": " << r.message;
    EXPECT_LT(r.iterations, 1000) << Name(m);  // detected early, not at the cap
  }
}

TEST(IterativeUnstable, SignFunctionRejectsUnstableF) {
  const Matrix Q = RandomPsd(5, 5, 81);
  Matrix mixed = Matrix::Zero(5, 5);
  mixed.diagonal() << -1.0, -2.0, 3.0, -0.5, 1.5;
  mixed += 0.1 * RandomNormal(5, 5, 82);
  for (const Matrix& F : {Matrix(-RandomStableContinuous(5, 83)), mixed}) {
    Matrix P;
    const IterationResult r = SignContinuous(F, Q, kTol, 100, &P);
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find("sign function: F is not stable"), std::string::npos) << r.message;
  }
}

TEST(IterativeUnstable, CayleyRejectsUnstableF) {
  Matrix F = RandomStableContinuous(6, 91);
  F.diagonal().array() += 2.0;  // eigenvalue disk now centred at +0.5
  const Matrix Q = RandomPsd(6, 6, 92);
  for (bool doubling : {false, true}) {
    Matrix P;
    const IterationResult r = CayleyContinuous(F, Q, 0.0, doubling, kTol, 100000, &P);
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find("not stable"), std::string::npos) << r.message;
    EXPECT_LT(r.iterations, 1000);
  }
  // With the eigenvalues the instability is found before any iteration.
  const ComplexVector eig = F.eigenvalues();
  Matrix P;
  const IterationResult r = CayleyContinuous(F, Q, 0.0, true, kTol, 100, &P, &eig);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_NE(r.message.find("F is not stable"), std::string::npos) << r.message;
}

TEST(IterativeUnstable, CayleyShiftOnAnEigenvalueIsSingular) {
  Matrix F = Matrix::Zero(2, 2);
  F.diagonal() << -1.0, 2.0;
  const Matrix Q = Matrix::Identity(2, 2);
  Matrix P;
  const IterationResult r = CayleyContinuous(F, Q, 2.0, true, kTol, 100, &P);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.message.find("singular"), std::string::npos) << r.message;
}

TEST(IterativeUnstable, SingularFIsRejected) {
  Matrix F = Matrix::Zero(2, 2);
  F(0, 0) = -1.0;  // eigenvalue 0
  const Matrix Q = Matrix::Identity(2, 2);
  Matrix P;
  IterationResult r = SignContinuous(F, Q, kTol, 100, &P);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.message.find("singular"), std::string::npos) << r.message;
  r = CayleyContinuous(F, Q, 0.0, false, kTol, 100, &P);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.message.find("singular"), std::string::npos) << r.message;
}

TEST(IterativeUnstable, ImaginaryAxisEigenvaluesAreRejected) {
  Matrix F(2, 2);
  F << 0.0, 1.0, -1.0, 0.0;  // eigenvalues +-i: Z_1 = (F + F^{-1}) / 2 = 0
  const Matrix Q = Matrix::Identity(2, 2);
  Matrix P;
  IterationResult r = SignContinuous(F, Q, kTol, 100, &P);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.message.find("imaginary axis"), std::string::npos) << r.message;
  EXPECT_LE(r.iterations, 2);
  for (bool doubling : {false, true}) {  // rho(A_c) = 1 exactly: never converges
    r = CayleyContinuous(F, Q, 1.0, doubling, kTol, 2000, &P);
    EXPECT_FALSE(r.converged);
    EXPECT_FALSE(r.message.empty());
    EXPECT_FALSE(r.warnings.empty());  // rho(A_c) >= 0.99
  }
}

// ---------------------------------------------------------------------------------------------
// Cayley shifts.

double CayleyRadius(const ComplexVector& eig, double p) {
  double rho = 0.0;
  for (Eigen::Index i = 0; i < eig.size(); ++i)
    rho = std::max(rho, std::abs(eig(i) + p) / std::abs(eig(i) - p));
  return rho;
}

TEST(IterativeCayley, ExplicitShiftsAreUsedAndWork) {
  const int n = 8;
  const Matrix F = RandomStableContinuous(n, 101);
  const Matrix Q = RandomPsd(n, 2, 102);
  const Matrix reference = KroneckerContinuous(F, Q);
  for (double p : {0.3, 1.0, 5.0}) {
    for (bool doubling : {false, true}) {
      Matrix P;
      const IterationResult r = CayleyContinuous(F, Q, p, doubling, kTol, 100000, &P);
      ASSERT_TRUE(r.converged) << r.message;
      EXPECT_EQ(r.shift, p);
      EXPECT_LE(ContinuousResidual(F, P, Q), kResidualBound);
      EXPECT_LE(RelativeDifference(P, reference), 1e-12);
    }
  }
}

TEST(IterativeCayley, AutomaticShiftsAreGood) {
  const int n = 30;
  const Matrix F = RandomStableContinuous(n, 111);
  const Matrix Q = RandomPsd(n, n, 112);
  const ComplexVector eig = F.eigenvalues();
  Matrix P;
  const IterationResult estimated = CayleyContinuous(F, Q, 0.0, false, kTol, 100000, &P);
  ASSERT_TRUE(estimated.converged) << estimated.message;
  const IterationResult exact = CayleyContinuous(F, Q, 0.0, false, kTol, 100000, &P, &eig);
  ASSERT_TRUE(exact.converged) << exact.message;
  ASSERT_GT(estimated.shift, 0.0);
  ASSERT_GT(exact.shift, 0.0);
  // The eigenvalue-based shift minimizes rho(A_c): better than nearby shifts and the estimate.
  const double rho = CayleyRadius(eig, exact.shift);
  EXPECT_LE(rho, CayleyRadius(eig, 0.9 * exact.shift));
  EXPECT_LE(rho, CayleyRadius(eig, 1.1 * exact.shift));
  EXPECT_LE(rho, CayleyRadius(eig, estimated.shift) + 1e-12);
  EXPECT_LE(exact.iterations, estimated.iterations);
  // The estimated shift is within a factor 3 of the optimum for this well-behaved spectrum.
  EXPECT_LE(estimated.shift, 3.0 * exact.shift);
  EXPECT_GE(estimated.shift, exact.shift / 3.0);
  EXPECT_LE(ContinuousResidual(F, P, Q), kResidualBound);
}

TEST(IterativeCayley, WidelySpreadSpectrumWarnsButConverges) {
  // Eigenvalues -1e-4 and -1e4: rho(A_c) >= (1 - 1e-4) / (1 + 1e-4) for any single shift.
  Matrix F(2, 2);
  F << -1e-4, 1.0, 0.0, -1e4;
  const Matrix Q = Matrix::Identity(2, 2);
  Matrix P;
  const IterationResult r = CayleyContinuous(F, Q, 0.0, true, kTol, 100, &P);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_FALSE(r.warnings.empty());
  EXPECT_LE(ContinuousResidual(F, P, Q), kResidualBound);
  EXPECT_LE(RelativeDifference(P, KroneckerContinuous(F, Q)), 1e-10);
}

// ---------------------------------------------------------------------------------------------
// Scaling and bad input.

TEST(IterativeSign, ExtremeScalesDoNotOverflow) {
  // det(F) is 1e(+-3600) here: the determinant scaling must be computed in logarithms.
  const int n = 30;
  const Matrix F0 = RandomStableContinuous(n, 121);
  const Matrix Q = RandomPsd(n, n, 122);
  for (double scale : {1e120, 1e-120}) {
    const Matrix F = scale * F0;
    Matrix P;
    const IterationResult r = SignContinuous(F, Q, kTol, 100, &P);
    ASSERT_TRUE(r.converged) << scale << ": " << r.message;
    EXPECT_LE(ContinuousResidual(F, P, Q), kResidualBound) << scale;
    EXPECT_LE(r.iterations, 20);
  }
}

TEST(IterativeInput, EmptyProblemsConverge) {
  const Matrix E(0, 0);
  for (Method m : {Method::kSmith, Method::kDoubling, Method::kCayleySmith,
                   Method::kCayleyDoubling, Method::kSign}) {
    Matrix P = Matrix::Ones(2, 2);
    const IterationResult r = SolveWith(m, E, E, &P);
    EXPECT_TRUE(r.converged) << Name(m) << ": " << r.message;
    EXPECT_EQ(r.iterations, 0);
    EXPECT_EQ(P.size(), 0);
  }
}

TEST(IterativeInput, BadInputGivesAMessage) {
  const Matrix A = RandomStableDiscrete(3, 131);
  const Matrix Q = RandomPsd(3, 3, 132);
  Matrix A_nan = A;
  A_nan(1, 2) = kNaN;
  Matrix Q_inf = Q;
  Q_inf(0, 0) = kInf;
  const Matrix wrong(3, 2);
  for (Method m : {Method::kSmith, Method::kDoubling, Method::kCayleySmith,
                   Method::kCayleyDoubling, Method::kSign}) {
    Matrix P;
    IterationResult r = SolveWith(m, A_nan, Q, &P);
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find("non-finite"), std::string::npos) << Name(m) << ": " << r.message;
    r = SolveWith(m, A, Q_inf, &P);
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find("non-finite"), std::string::npos) << Name(m) << ": " << r.message;
    r = SolveWith(m, A, wrong, &P);
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find("expected 3 x 3"), std::string::npos) << Name(m) << ": "
                                                                     << r.message;
    r = SolveWith(m, wrong, Q, &P);
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find("not square"), std::string::npos) << Name(m) << ": " << r.message;
    r = SolveWith(m, A, Q, nullptr);
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find("null"), std::string::npos) << Name(m) << ": " << r.message;
    r = SolveWith(m, A, Q, &P, 10, kNaN);
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find("tolerance"), std::string::npos) << Name(m) << ": " << r.message;
  }
  Matrix P;
  for (const IterationResult& r :
       {SmithStein(A, Q, kTol, -1, &P), DoublingStein(A, Q, kTol, -1, &P),
        CayleyContinuous(-A, Q, 0.0, true, kTol, -1, &P), SignContinuous(-A, Q, kTol, -1, &P)}) {
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find("max_iterations"), std::string::npos) << r.message;
  }
  const Matrix F = RandomStableContinuous(3, 133);
  for (double bad_shift : {-1.0, kNaN, kInf}) {
    const IterationResult r = CayleyContinuous(F, Q, bad_shift, true, kTol, 100, &P);
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find("shift"), std::string::npos) << r.message;
  }
  const ComplexVector too_few(2);
  const IterationResult r = CayleyContinuous(F, Q, 0.0, true, kTol, 100, &P, &too_few);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.message.find("eigenvalues"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace covprop
