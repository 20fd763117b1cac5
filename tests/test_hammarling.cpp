// Tests of Hammarling's method (internal::HammarlingContinuous / HammarlingDiscrete).
// Every check compares with something independent of the code under test: the equation's
// residual, a Kronecker-product solve, closed forms, the Cholesky factor of the reference
// solution, or invariances the exact factor must have.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/QR>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "covprop/solvers/internal/hammarling.hpp"
#include "covprop/solvers/internal/schur.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using Eigen::Index;
using internal::ComputeRealSchur;
using internal::RealSchurForm;

enum class Kind { kContinuous, kDiscrete };

const char* KindName(Kind kind) { return kind == Kind::kContinuous ? "continuous" : "discrete"; }

// Schur form + Hammarling. Fails the test (not just returns false) if the Schur step fails.
bool Solve(Kind kind, const Matrix& A, const Matrix& B, Matrix* L, std::string* error) {
  RealSchurForm schur;
  std::string schur_error;
  const bool schur_ok = ComputeRealSchur(A, &schur, &schur_error);
  EXPECT_TRUE(schur_ok) << schur_error;
  if (!schur_ok) return false;
  return kind == Kind::kContinuous ? internal::HammarlingContinuous(schur, B, L, error)
                                   : internal::HammarlingDiscrete(schur, B, L, error);
}

// Solves and asserts success.
Matrix SolveOk(Kind kind, const Matrix& A, const Matrix& B) {
  Matrix L;
  std::string error;
  EXPECT_TRUE(Solve(kind, A, B, &L, &error)) << error;
  return L;
}

// docs/conventions.md relative residuals.
double RelativeResidual(Kind kind, const Matrix& A, const Matrix& P, const Matrix& Q) {
  if (kind == Kind::kContinuous) {
    const double denom = 2.0 * A.norm() * P.norm() + Q.norm();
    return denom > 0 ? (A * P + P * A.transpose() + Q).norm() / denom : 0.0;
  }
  const double denom = A.squaredNorm() * P.norm() + P.norm() + Q.norm();
  return denom > 0 ? (A * P * A.transpose() - P + Q).norm() / denom : 0.0;
}

// Reference: vec(A P) = (I (x) A) vec P, vec(P A^T) = (A (x) I) vec P, vec(A P A^T) = (A (x) A)
// vec P, solved with full-pivoting LU on the n^2 x n^2 system.
Matrix KroneckerReference(Kind kind, const Matrix& A, const Matrix& Q) {
  const Index n = A.rows();
  const Index N = n * n;
  Matrix K = Matrix::Zero(N, N);
  const Matrix I = Matrix::Identity(n, n);
  for (Index j = 0; j < n; ++j)
    for (Index i = 0; i < n; ++i)
      for (Index l = 0; l < n; ++l)
        for (Index k = 0; k < n; ++k) {
          // Row of P(i, j) (index i + n j), column of P(k, l) (index k + n l).
          const double entry = kind == Kind::kContinuous ? I(j, l) * A(i, k) + A(j, l) * I(i, k)
                                                         : A(j, l) * A(i, k) - I(j, l) * I(i, k);
          K(i + n * j, k + n * l) = entry;
        }
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(Q.data(), N);
  const Eigen::VectorXd p = K.fullPivLu().solve(-q);
  return Eigen::Map<const Matrix>(p.data(), n, n);
}

bool IsLowerTriangular(const Matrix& L) {
  for (Index j = 0; j < L.cols(); ++j)
    for (Index i = 0; i < j && i < L.rows(); ++i)
      if (L(i, j) != 0.0) return false;
  return true;
}

int CountTwoByTwoBlocks(const Matrix& A) {
  RealSchurForm schur;
  std::string error;
  EXPECT_TRUE(ComputeRealSchur(A, &schur, &error)) << error;
  int blocks = 0;
  for (Index i = 0; i < schur.T.rows();) {
    const int size = internal::SchurBlockSize(schur.T, i);
    blocks += size == 2;
    i += size;
  }
  return blocks;
}

// The structural and residual checks every successful solve must pass.
void ExpectValidFactor(Kind kind, const Matrix& A, const Matrix& B, const Matrix& L,
                       double tol = 1e-13) {
  const Index n = A.rows();
  ASSERT_EQ(L.rows(), n);
  ASSERT_EQ(L.cols(), n);
  EXPECT_TRUE(IsLowerTriangular(L));
  for (Index j = 0; j < n; ++j) EXPECT_GE(L(j, j), 0.0) << "diagonal entry " << j;
  const Matrix P = L * L.transpose();
  const Matrix Q = B * B.transpose();
  EXPECT_LE(RelativeResidual(kind, A, P, Q), tol);
}

Matrix RandomStable(Kind kind, Index n, unsigned seed) {
  return kind == Kind::kContinuous ? test::RandomStableContinuous(n, seed)
                                   : test::RandomStableDiscrete(n, seed);
}

Matrix RandomOrthogonal(Index n, unsigned seed) {
  const Eigen::HouseholderQR<Matrix> qr(test::RandomNormal(n, n, seed));
  return qr.householderQ() * Matrix::Identity(n, n);
}

// V D V^{-1} with a mildly conditioned V (orthogonal times diagonal in [1, 2]).
Matrix SimilarTo(const Matrix& D, unsigned seed) {
  const Index n = D.rows();
  const Matrix Q = RandomOrthogonal(n, seed);
  Eigen::VectorXd s(n);
  for (Index i = 0; i < n; ++i) s(i) = 1.0 + static_cast<double>(i) / std::max<Index>(n - 1, 1);
  const Matrix V = Q * s.asDiagonal() * RandomOrthogonal(n, seed + 1000);
  return V * D * V.inverse();
}

const Kind kKinds[] = {Kind::kContinuous, Kind::kDiscrete};

TEST(Hammarling, RandomProblemsAllSizes) {
  int blocks_seen = 0;
  for (Kind kind : kKinds) {
    for (Index n : {1, 2, 3, 10, 50, 150}) {
      for (Index m : {Index{1}, Index{3}, n + 2}) {
        SCOPED_TRACE(std::string(KindName(kind)) + " n=" + std::to_string(n) +
                     " m=" + std::to_string(m));
        const unsigned seed = static_cast<unsigned>(100 * n + m);
        const Matrix A = RandomStable(kind, n, seed);
        const Matrix B = test::RandomNormal(n, m, seed + 7);
        if (kind == Kind::kContinuous) blocks_seen += CountTwoByTwoBlocks(A);
        const Matrix L = SolveOk(kind, A, B);
        ExpectValidFactor(kind, A, B, L);
        if (n <= 10) {
          const Matrix P_ref = KroneckerReference(kind, A, B * B.transpose());
          const Matrix P = L * L.transpose();
          EXPECT_LE((P - P_ref).norm(), 1e-12 * P_ref.norm());
        }
      }
    }
  }
  // The random continuous matrices must exercise the 2x2-block (complex pair) path.
  EXPECT_GT(blocks_seen, 10);
}

TEST(Hammarling, FullRankFactorIsTheCholeskyFactor) {
  // With diag(L) >= 0 and P > 0 the factor is unique: it must be chol(P_ref).
  for (Kind kind : kKinds) {
    for (Index n : {2, 5, 9}) {
      SCOPED_TRACE(std::string(KindName(kind)) + " n=" + std::to_string(n));
      const Matrix A = RandomStable(kind, n, 31 + static_cast<unsigned>(n));
      const Matrix B = test::RandomNormal(n, n + 2, 77);
      const Matrix L = SolveOk(kind, A, B);
      const Matrix P_ref = KroneckerReference(kind, A, B * B.transpose());
      const Eigen::LLT<Matrix> llt(P_ref);
      ASSERT_EQ(llt.info(), Eigen::Success);
      const Matrix L_ref = llt.matrixL();
      EXPECT_LE((L - L_ref).norm(), 1e-12 * L_ref.norm());
    }
  }
}

TEST(Hammarling, FactorDependsOnlyOnBBt) {
  // B, -B, B Q (Q orthogonal) and [B 0] have the same B B^T, hence the same unique L.
  for (Kind kind : kKinds) {
    const Index n = 12, m = 4;
    const Matrix A = RandomStable(kind, n, 5);
    const Matrix B = test::RandomNormal(n, m, 6);
    const Matrix L = SolveOk(kind, A, B);
    Matrix B_padded = Matrix::Zero(n, m + 3);
    B_padded.leftCols(m) = B;
    const Matrix B_rotated = B * RandomOrthogonal(m, 8);
    // Full-rank variant: with m >= n the factor is unique, so compare L itself.
    const Matrix B_full = test::RandomNormal(n, n + 1, 9);
    const Matrix L_full = SolveOk(kind, A, B_full);
    const Matrix L_full_rotated = SolveOk(kind, A, B_full * RandomOrthogonal(n + 1, 10));
    const Matrix L_full_neg = SolveOk(kind, A, -B_full);
    EXPECT_LE((L_full_rotated - L_full).norm(), 1e-13 * L_full.norm()) << KindName(kind);
    EXPECT_LE((L_full_neg - L_full).norm(), 1e-14 * L_full.norm()) << KindName(kind);
    // Rank m < n: L is not unique, but P = L L^T is.
    const Matrix P = L * L.transpose();
    for (const Matrix& Bv : {B_padded, B_rotated, Matrix(-B)}) {
      const Matrix Lv = SolveOk(kind, A, Bv);
      EXPECT_LE((Lv * Lv.transpose() - P).norm(), 1e-13 * P.norm()) << KindName(kind);
    }
  }
}

TEST(Hammarling, RankDeficientSolution) {
  // A = V blockdiag(A1, A2) V^T, B = V [b1; 0]: P = V blockdiag(P1, 0) V^T has rank 4 of 6.
  for (Kind kind : kKinds) {
    SCOPED_TRACE(KindName(kind));
    const Index n1 = 4, n2 = 2, n = n1 + n2;
    Matrix Ab = Matrix::Zero(n, n);
    Ab.topLeftCorner(n1, n1) = RandomStable(kind, n1, 41);
    Ab.bottomRightCorner(n2, n2) = RandomStable(kind, n2, 42);
    Ab.topRightCorner(n1, n2) = test::RandomNormal(n1, n2, 43);  // no coupling into block 2
    Matrix Bb = Matrix::Zero(n, 1);
    Bb.topRows(n1) = test::RandomNormal(n1, 1, 44);
    const Matrix V = RandomOrthogonal(n, 45);
    const Matrix A = V * Ab * V.transpose();
    const Matrix B = V * Bb;
    const Matrix L = SolveOk(kind, A, B);
    ExpectValidFactor(kind, A, B, L);
    const Matrix P = L * L.transpose();
    const Matrix P_ref = KroneckerReference(kind, A, B * B.transpose());
    EXPECT_LE((P - P_ref).norm(), 1e-12 * P_ref.norm());
    // The factor itself has rank 4: two singular values at rounding level (a factor recovered
    // from P by a clamped Cholesky would leave them near sqrt(eps) ~ 1e-8).
    const Eigen::JacobiSVD<Matrix> svd(L);
    const Eigen::VectorXd sv = svd.singularValues();
    EXPECT_GT(sv(n1 - 1), 1e-6 * sv(0));
    EXPECT_LE(sv(n1), 1e-12 * sv(0));
    EXPECT_GE(test::RelativeMinEigenvalue(P), -1e-14);
  }
}

TEST(Hammarling, SingleInputMatchesReference) {
  // m = 1: P is positive semidefinite and typically very ill conditioned; L L^T still matches.
  for (Kind kind : kKinds) {
    for (Index n : {3, 8, 10}) {
      SCOPED_TRACE(std::string(KindName(kind)) + " n=" + std::to_string(n));
      const Matrix A = RandomStable(kind, n, 51 + static_cast<unsigned>(n));
      const Matrix B = test::RandomNormal(n, 1, 52);
      const Matrix L = SolveOk(kind, A, B);
      ExpectValidFactor(kind, A, B, L);
      const Matrix P = L * L.transpose();
      const Matrix P_ref = KroneckerReference(kind, A, B * B.transpose());
      EXPECT_LE((P - P_ref).norm(), 1e-12 * P_ref.norm());
    }
  }
}

TEST(Hammarling, ZeroRightHandSide) {
  for (Kind kind : kKinds) {
    for (Index n : {1, 4, 11}) {
      const Matrix A = RandomStable(kind, n, 61);
      const Matrix L_zero = SolveOk(kind, A, Matrix::Zero(n, 3));
      const Matrix L_empty = SolveOk(kind, A, Matrix(n, 0));
      EXPECT_TRUE(L_zero == Matrix::Zero(n, n)) << KindName(kind);
      EXPECT_EQ(L_empty.rows(), n);
      EXPECT_EQ(L_empty.cols(), n);
      EXPECT_TRUE(L_empty == Matrix::Zero(n, n)) << KindName(kind);
    }
  }
}

TEST(Hammarling, EmptyAndScalar) {
  for (Kind kind : kKinds) {
    const Matrix L0 = SolveOk(kind, Matrix(0, 0), Matrix(0, 2));
    EXPECT_EQ(L0.rows(), 0);
    EXPECT_EQ(L0.cols(), 0);
  }
  // n = 1: a p + p a + |b|^2 = 0 and a^2 p - p + |b|^2 = 0.
  Matrix b(1, 3);
  b << 1.0, -2.0, 3.0;  // |b|^2 = 14
  const Matrix Lc = SolveOk(Kind::kContinuous, Matrix::Constant(1, 1, -0.7), b);
  EXPECT_NEAR(Lc(0, 0), std::sqrt(14.0 / 1.4), 1e-15 * std::sqrt(10.0));
  const Matrix Ld = SolveOk(Kind::kDiscrete, Matrix::Constant(1, 1, -0.5), b);
  EXPECT_NEAR(Ld(0, 0), std::sqrt(14.0 / 0.75), 1e-15 * std::sqrt(14.0 / 0.75));
}

TEST(Hammarling, DiagonalAClosedForm) {
  // Diagonal A: P_ij = Q_ij / (-(a_i + a_j)) and P_ij = Q_ij / (1 - a_i a_j).
  const Index n = 7;
  const Matrix B = test::RandomNormal(n, 3, 71);
  const Matrix Q = B * B.transpose();
  Eigen::VectorXd ac(n), ad(n);
  ac << -0.1, -1.0, -2.5, -0.7, -3.0, -1.0, -0.05;
  ad << 0.9, -0.5, 0.0, 0.3, -0.95, 0.5, 0.1;
  Matrix Pc(n, n), Pd(n, n);
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < n; ++j) {
      Pc(i, j) = -Q(i, j) / (ac(i) + ac(j));
      Pd(i, j) = Q(i, j) / (1.0 - ad(i) * ad(j));
    }
  const Matrix Lc = SolveOk(Kind::kContinuous, Matrix(ac.asDiagonal()), B);
  const Matrix Ld = SolveOk(Kind::kDiscrete, Matrix(ad.asDiagonal()), B);
  EXPECT_LE((Lc * Lc.transpose() - Pc).norm(), 1e-14 * Pc.norm());
  EXPECT_LE((Ld * Ld.transpose() - Pd).norm(), 1e-14 * Pd.norm());
}

TEST(Hammarling, OnlyComplexPairs) {
  const Index pairs = 5, n = 2 * pairs;
  Matrix Dc = Matrix::Zero(n, n), Dd = Matrix::Zero(n, n);
  for (Index k = 0; k < pairs; ++k) {
    const double re = -0.2 - 0.4 * k, im = 0.5 + 0.7 * k;
    Dc.block(2 * k, 2 * k, 2, 2) << re, im, -im, re;
    const double radius = 0.3 + 0.13 * k, angle = 0.4 + 0.5 * k;
    Dd.block(2 * k, 2 * k, 2, 2) << radius * std::cos(angle), radius * std::sin(angle),
        -radius * std::sin(angle), radius * std::cos(angle);
  }
  for (Kind kind : kKinds) {
    SCOPED_TRACE(KindName(kind));
    const Matrix A = SimilarTo(kind == Kind::kContinuous ? Dc : Dd, 81);
    ASSERT_EQ(CountTwoByTwoBlocks(A), pairs);
    for (Index m : {1, 3, 12}) {
      const Matrix B = test::RandomNormal(n, m, 82 + static_cast<unsigned>(m));
      const Matrix L = SolveOk(kind, A, B);
      ExpectValidFactor(kind, A, B, L);
      const Matrix P_ref = KroneckerReference(kind, A, B * B.transpose());
      EXPECT_LE((L * L.transpose() - P_ref).norm(), 1e-12 * P_ref.norm()) << "m=" << m;
    }
  }
}

TEST(Hammarling, OnlyRealEigenvalues) {
  const Index n = 9;
  Eigen::VectorXd dc(n), dd(n);
  for (Index i = 0; i < n; ++i) {
    dc(i) = -0.3 - 0.45 * i;
    dd(i) = -0.85 + 0.2 * i;
  }
  for (Kind kind : kKinds) {
    SCOPED_TRACE(KindName(kind));
    const Matrix A = SimilarTo(Matrix((kind == Kind::kContinuous ? dc : dd).asDiagonal()), 91);
    ASSERT_EQ(CountTwoByTwoBlocks(A), 0);
    for (Index m : {1, 3, 11}) {
      const Matrix B = test::RandomNormal(n, m, 92 + static_cast<unsigned>(m));
      const Matrix L = SolveOk(kind, A, B);
      ExpectValidFactor(kind, A, B, L);
      const Matrix P_ref = KroneckerReference(kind, A, B * B.transpose());
      EXPECT_LE((L * L.transpose() - P_ref).norm(), 1e-12 * P_ref.norm()) << "m=" << m;
    }
  }
}

TEST(Hammarling, NonStandardizedSchurBlocks) {
  // A quasi-triangular T from elsewhere need not have LAPACK's standardized 2x2 blocks: a complex
  // pair with unequal diagonal, and a 2x2 block with real eigenvalues (-1.5 +- sqrt(1.25)).
  Matrix T_complex(3, 3), T_real(3, 3);
  T_complex << -1.0, 2.0, 0.3, -3.0, -2.0, 1.0, 0.0, 0.0, -0.5;
  T_real << -1.0, 2.0, 0.3, 0.5, -2.0, 1.0, 0.0, 0.0, -0.5;
  for (Kind kind : kKinds) {
    for (const Matrix& T0 : {T_complex, T_real}) {
      SCOPED_TRACE(KindName(kind));
      RealSchurForm schur;
      schur.T = kind == Kind::kContinuous ? T0 : Matrix(0.3 * T0);
      schur.U = RandomOrthogonal(3, 131);
      const Matrix A = schur.U * schur.T * schur.U.transpose();
      const Matrix B = test::RandomNormal(3, 2, 132);
      Matrix L;
      std::string error;
      const bool ok = kind == Kind::kContinuous
                          ? internal::HammarlingContinuous(schur, B, &L, &error)
                          : internal::HammarlingDiscrete(schur, B, &L, &error);
      ASSERT_TRUE(ok) << error;
      ExpectValidFactor(kind, A, B, L);
      const Matrix P_ref = KroneckerReference(kind, A, B * B.transpose());
      EXPECT_LE((L * L.transpose() - P_ref).norm(), 1e-13 * P_ref.norm());
    }
  }
}

TEST(Hammarling, SeedExample4_9HarmonicResonator) {
  // docs/references.md#corrections (verified as printed): F = [[0, 1], [-(w^2 + 1/tau^2),
  // -2/tau]], Q = diag(0, q),
  // P = q tau / (4 (w^2 + 1/tau^2)) diag(1, w^2 + 1/tau^2). P is diagonal, so L = sqrt(P).
  const double w = 2.0, tau = 5.0, q = 0.3;
  const double c = w * w + 1.0 / (tau * tau);
  Matrix F(2, 2);
  F << 0.0, 1.0, -c, -2.0 / tau;
  Matrix B(2, 1);
  B << 0.0, std::sqrt(q);
  ASSERT_EQ(CountTwoByTwoBlocks(F), 1);  // eigenvalues -1/tau +- i w
  const Matrix L = SolveOk(Kind::kContinuous, F, B);
  const double p11 = q * tau / (4.0 * c), p22 = p11 * c;
  EXPECT_NEAR(L(0, 0), std::sqrt(p11), 1e-14 * std::sqrt(p11));
  EXPECT_NEAR(L(1, 1), std::sqrt(p22), 1e-14 * std::sqrt(p22));
  EXPECT_NEAR(L(1, 0), 0.0, 1e-14 * std::sqrt(p22));
  EXPECT_EQ(L(0, 1), 0.0);
}

TEST(Hammarling, NilpotentDiscrete) {
  // Eigenvalues all 0: P = Q + A Q A^T + A^2 Q A^2^T exactly (A^3 = 0).
  Matrix A(3, 3);
  A << 0.0, 1.5, -0.4, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0;
  const Matrix B = test::RandomNormal(3, 2, 101);
  const Matrix Q = B * B.transpose();
  const Matrix A2 = A * A;
  const Matrix P = Q + A * Q * A.transpose() + A2 * Q * A2.transpose();
  const Matrix L = SolveOk(Kind::kDiscrete, A, B);
  EXPECT_TRUE(IsLowerTriangular(L));
  EXPECT_LE((L * L.transpose() - P).norm(), 1e-14 * P.norm());
}

TEST(Hammarling, HugeFactorDoesNotOverflow) {
  // B B^T would overflow (entries ~1e400); the factor scales linearly, L(c B) = c L(B).
  for (Kind kind : kKinds) {
    const Matrix A = RandomStable(kind, 6, 111);
    const Matrix B = test::RandomNormal(6, 8, 112);
    const double c = 1e200;
    const Matrix L = SolveOk(kind, A, B);
    const Matrix L_big = SolveOk(kind, A, c * B);
    ASSERT_TRUE(L_big.allFinite());
    EXPECT_LE((L_big / c - L).norm(), 1e-13 * L.norm()) << KindName(kind);
  }
}

TEST(Hammarling, UnstableContinuousRejected) {
  Matrix L;
  std::string error;
  Matrix A(2, 2);
  A << -1.0, 2.0, 0.0, 0.5;  // eigenvalue +0.5
  EXPECT_FALSE(Solve(Kind::kContinuous, A, Matrix::Ones(2, 1), &L, &error));
  EXPECT_NE(error.find("eigenvalue"), std::string::npos) << error;
  EXPECT_NE(error.find("0.5"), std::string::npos) << error;

  Matrix marginal(2, 2);
  marginal << 0.0, 1.0, -1.0, 0.0;  // +-i: Re = 0 exactly
  error.clear();
  EXPECT_FALSE(Solve(Kind::kContinuous, marginal, Matrix::Ones(2, 1), &L, &error));
  EXPECT_NE(error.find("eigenvalue"), std::string::npos) << error;
  error.clear();
  EXPECT_FALSE(Solve(Kind::kContinuous, Matrix::Zero(1, 1), Matrix::Ones(1, 1), &L, &error));
  EXPECT_NE(error.find("eigenvalue"), std::string::npos) << error;
  // Unstable even when B = 0 (the equation itself is the problem).
  error.clear();
  EXPECT_FALSE(Solve(Kind::kContinuous, A, Matrix::Zero(2, 1), &L, &error));
  EXPECT_FALSE(error.empty());
}

TEST(Hammarling, UnstableDiscreteRejected) {
  Matrix L;
  std::string error;
  Matrix A(2, 2);
  A << 0.3, 1.0, 0.0, 1.25;  // |eigenvalue| = 1.25
  EXPECT_FALSE(Solve(Kind::kDiscrete, A, Matrix::Ones(2, 1), &L, &error));
  EXPECT_NE(error.find("eigenvalue"), std::string::npos) << error;
  EXPECT_NE(error.find("1.25"), std::string::npos) << error;

  Matrix rotation(2, 2);
  rotation << 0.0, 1.0, -1.0, 0.0;  // +-i: |l| = 1 exactly
  error.clear();
  EXPECT_FALSE(Solve(Kind::kDiscrete, rotation, Matrix::Ones(2, 1), &L, &error));
  EXPECT_NE(error.find("eigenvalue"), std::string::npos) << error;
  Matrix unit_root(2, 2);
  unit_root << 0.5, 0.2, 0.0, -1.0;  // eigenvalue -1
  error.clear();
  EXPECT_FALSE(Solve(Kind::kDiscrete, unit_root, Matrix::Ones(2, 1), &L, &error));
  EXPECT_NE(error.find("eigenvalue"), std::string::npos) << error;
}

TEST(Hammarling, BadInputRejected) {
  const Matrix A = test::RandomStableContinuous(4, 121);
  const Matrix Ad = test::RandomStableDiscrete(4, 121);
  Matrix L;
  std::string error;
  for (double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    Matrix B = Matrix::Ones(4, 2);
    B(2, 1) = bad;
    error.clear();
    EXPECT_FALSE(Solve(Kind::kContinuous, A, B, &L, &error));
    EXPECT_NE(error.find("non-finite"), std::string::npos) << error;
    error.clear();
    EXPECT_FALSE(Solve(Kind::kDiscrete, Ad, B, &L, &error));
    EXPECT_NE(error.find("non-finite"), std::string::npos) << error;
  }
  // Wrong number of rows in B.
  error.clear();
  EXPECT_FALSE(Solve(Kind::kContinuous, A, Matrix::Ones(3, 2), &L, &error));
  EXPECT_NE(error.find("rows"), std::string::npos) << error;
  // Inconsistent Schur form and null output.
  RealSchurForm broken;
  broken.T = Matrix::Identity(3, 3) * -1.0;
  broken.U = Matrix::Identity(2, 2);
  error.clear();
  EXPECT_FALSE(internal::HammarlingContinuous(broken, Matrix::Ones(3, 1), &L, &error));
  EXPECT_FALSE(error.empty());
  RealSchurForm ok;
  ASSERT_TRUE(ComputeRealSchur(A, &ok, &error));
  EXPECT_FALSE(internal::HammarlingContinuous(ok, Matrix::Ones(4, 1), nullptr, &error));
  // A null error pointer is allowed on both paths (A's eigenvalues are near -1.5, so the
  // discrete solver must refuse them).
  EXPECT_TRUE(internal::HammarlingContinuous(ok, Matrix::Ones(4, 1), &L, nullptr));
  EXPECT_FALSE(internal::HammarlingDiscrete(ok, Matrix::Ones(4, 1), &L, nullptr));
}

}  // namespace
}  // namespace covprop
