// Quasi-triangular kernels of Bartels-Stewart: residuals on real Schur forms of random matrices,
// sizes straddling the recursion's base size, symmetric and general right-hand sides.
#include <gtest/gtest.h>

#include <limits>

#include "covprop/solvers/internal/bartels_stewart.hpp"
#include "covprop/solvers/internal/psd_components.hpp"
#include "covprop/solvers/internal/schur.hpp"
#include "covprop/solvers/internal/triangular.hpp"
#include "test_support.hpp"

namespace covprop::internal {
namespace {

RealSchurForm SchurFormOf(const Matrix& A) {
  RealSchurForm s;
  std::string error;
  EXPECT_TRUE(ComputeRealSchur(A, &s, &error)) << error;
  return s;
}

Matrix SchurOf(const Matrix& A) { return SchurFormOf(A).T; }

// Stable test matrix of either kind (spectral radius 0.8 for the discrete one).
Matrix StableOfKind(bool continuous, Eigen::Index n, unsigned seed) {
  return continuous ? test::RandomStableContinuous(n, seed)
                    : test::RandomStableDiscrete(n, seed, 0.8);
}

// Quasi-triangular T with complex pairs (continuous-stable spectrum).
Matrix RandomQuasiTriangular(Eigen::Index n, unsigned seed) {
  return SchurOf(test::RandomStableContinuous(n, seed));
}

class TriangularSizes : public ::testing::TestWithParam<int> {};

TEST_P(TriangularSizes, SylvesterResidual) {
  const int n = GetParam();
  const int m = n / 2 + 3;
  const Matrix T1 = RandomQuasiTriangular(m, 11 + n);
  const Matrix T2 = RandomQuasiTriangular(n, 12 + n);
  const Matrix C = test::RandomNormal(m, n, 13 + n);
  Matrix X = C;
  SolveSylvesterTriangular(T1, T2, X);
  const double r = (T1 * X + X * T2.transpose() - C).norm() /
                   ((T1.norm() + T2.norm()) * X.norm() + C.norm());
  EXPECT_LE(r, 1e-15 * 20);
}

TEST_P(TriangularSizes, SteinSylvesterResidual) {
  const int n = GetParam();
  const int m = n + 5;
  const Matrix T1 = SchurOf(test::RandomStableDiscrete(m, 21 + n, 0.9));
  const Matrix T2 = SchurOf(test::RandomStableDiscrete(n, 22 + n, 0.9));
  const Matrix C = test::RandomNormal(m, n, 23 + n);
  Matrix X = C;
  SolveSteinSylvesterTriangular(T1, T2, X);
  const double r = (T1 * X * T2.transpose() - X - C).norm() /
                   (T1.norm() * T2.norm() * X.norm() + X.norm() + C.norm());
  EXPECT_LE(r, 1e-15 * 20);
}

TEST_P(TriangularSizes, LyapunovSymmetricAndGeneral) {
  const int n = GetParam();
  const Matrix T = RandomQuasiTriangular(n, 31 + n);
  const Matrix Csym = test::RandomPsd(n, n, 32 + n);
  Matrix X = Csym;
  SolveLyapunovTriangular(T, X, true);
  EXPECT_EQ((X - X.transpose()).norm(), 0.0);
  double r = (T * X + X * T.transpose() - Csym).norm() / (2 * T.norm() * X.norm() + Csym.norm());
  EXPECT_LE(r, 1e-15 * 20);
  // The symmetric path must agree with the general one.
  Matrix Xg = Csym;
  SolveLyapunovTriangular(T, Xg, false);
  EXPECT_LE((X - Xg).norm(), 1e-12 * X.norm());

  const Matrix C = test::RandomNormal(n, n, 33 + n);
  Matrix Y = C;
  SolveLyapunovTriangular(T, Y, false);
  r = (T * Y + Y * T.transpose() - C).norm() / (2 * T.norm() * Y.norm() + C.norm());
  EXPECT_LE(r, 1e-15 * 20);
}

TEST_P(TriangularSizes, SteinSymmetricAndGeneral) {
  const int n = GetParam();
  const Matrix T = SchurOf(test::RandomStableDiscrete(n, 41 + n, 0.95));
  const Matrix Csym = test::RandomPsd(n, n, 42 + n);
  Matrix X = Csym;
  SolveSteinTriangular(T, X, true);
  EXPECT_EQ((X - X.transpose()).norm(), 0.0);
  double r = (T * X * T.transpose() - X - Csym).norm() /
             (T.norm() * T.norm() * X.norm() + X.norm() + Csym.norm());
  EXPECT_LE(r, 1e-15 * 20);
  Matrix Xg = Csym;
  SolveSteinTriangular(T, Xg, false);
  EXPECT_LE((X - Xg).norm(), 1e-12 * X.norm());

  const Matrix C = test::RandomNormal(n, n, 43 + n);
  Matrix Y = C;
  SolveSteinTriangular(T, Y, false);
  r = (T * Y * T.transpose() - Y - C).norm() /
      (T.norm() * T.norm() * Y.norm() + Y.norm() + C.norm());
  EXPECT_LE(r, 1e-15 * 20);
}

TEST_P(TriangularSizes, TransposedOperators) {
  const int n = GetParam();
  const Matrix T = RandomQuasiTriangular(n, 51 + n);
  const Matrix C = test::RandomNormal(n, n, 52 + n);
  Matrix X = C;
  SolveLyapunovTriangularTransposed(T, X, false);
  double r = (T.transpose() * X + X * T - C).norm() / (2 * T.norm() * X.norm() + C.norm());
  EXPECT_LE(r, 1e-15 * 20);
  const Matrix S = SchurOf(test::RandomStableDiscrete(n, 53 + n, 0.9));
  Matrix Y = C;
  SolveSteinTriangularTransposed(S, Y, false);
  r = (S.transpose() * Y * S - Y - C).norm() /
      (S.norm() * S.norm() * Y.norm() + Y.norm() + C.norm());
  EXPECT_LE(r, 1e-15 * 20);
}

// 31..33 and 63..66 straddle the base size and its first split; 2x2 blocks land on splits
// for some seeds.
INSTANTIATE_TEST_SUITE_P(Sizes, TriangularSizes,
                         ::testing::Values(1, 2, 3, 7, 31, 32, 33, 63, 64, 65, 66, 100, 151));

TEST(Triangular, KnownDiagonalSolution) {
  // T = diag(t): X_ij = C_ij / (t_i + t_j) exactly.
  const Vector t = (Vector(4) << -1.0, -2.0, -0.5, -4.0).finished();
  const Matrix T = t.asDiagonal();
  const Matrix C = test::RandomNormal(4, 4, 7);
  Matrix X = C;
  SolveLyapunovTriangular(T, X, false);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(X(i, j), C(i, j) / (t(i) + t(j)), 1e-15);
}

TEST(Triangular, TwoByTwoBlockAgainstKronecker) {
  // One complex pair: compare with the Kronecker solve.
  Matrix T(2, 2);
  T << -0.3, 2.0, -1.5, -0.3;
  const Matrix C = test::RandomNormal(2, 2, 3);
  Matrix X = C;
  SolveLyapunovTriangular(T, X, false);
  const Matrix I = Matrix::Identity(2, 2);
  Matrix K(4, 4);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      K.block(2 * j, 2 * i, 2, 2) = (i == j ? T : Matrix::Zero(2, 2)) + T(j, i) * I;
  const Eigen::Map<const Vector> c(C.data(), 4);
  const Vector x = K.fullPivLu().solve(c);
  EXPECT_LE((Eigen::Map<const Vector>(X.data(), 4) - x).norm(), 1e-14 * x.norm());
}

TEST(Triangular, EmptyIsFine) {
  Matrix T(0, 0), C(0, 0);
  SolveLyapunovTriangular(T, C, true);
  SolveSteinTriangular(T, C, false);
  EXPECT_EQ(C.size(), 0);
}

// The whole Bartels-Stewart step (transformation, quasi-triangular solve, back-transformation)
// with a caller workspace and with P overwriting Q: the same P as out of place, small residual.
TEST(BartelsStewart, WorkspaceAndInPlaceGiveTheSameSolution) {
  for (bool continuous : {true, false})
    for (int n : {3, 40, 300}) {
      const Matrix A = StableOfKind(continuous, n, 60);
      const RealSchurForm s = SchurFormOf(A);
      const Matrix Q = test::RandomPsd(n, n, 61);
      for (bool symmetric : {true, false}) {
        const Matrix Qs = symmetric ? Q : Matrix(Q + test::RandomNormal(n, n, 62));
        Matrix P, work, QP = Qs;
        BartelsStewartSolve(continuous, s.T, &s.U, Qs, symmetric, &P);
        BartelsStewartSolve(continuous, s.T, &s.U, QP, symmetric, &QP, &work);
        EXPECT_EQ(P, QP) << n;
        const Matrix R = continuous ? Matrix(A * P + P * A.transpose() + Qs)
                                    : Matrix(A * P * A.transpose() - P + Qs);
        EXPECT_LE(R.norm(), 1e-12 * (A.norm() * A.norm() * P.norm() + Qs.norm())) << n;
        if (symmetric) EXPECT_EQ(P, P.transpose());
      }
      // U = I (T given): in place too.
      Matrix P, TP = Q;
      BartelsStewartSolve(continuous, s.T, nullptr, Q, true, &P);
      BartelsStewartSolve(continuous, s.T, nullptr, TP, true, &TP);
      EXPECT_EQ(P, TP);
    }
}


// The symmetric kernels read only the upper triangle of C: NaN below the diagonal must not
// reach the solution (the factor-based transformation leaves garbage there).
TEST(Triangular, SymmetricKernelsReadOnlyTheUpperTriangle) {
  for (bool continuous : {true, false})
    for (int n : {5, 33, 100}) {
      const Matrix T = SchurOf(StableOfKind(continuous, n, 70));
      const Matrix C0 = test::RandomPsd(n, n, 71);
      Matrix X = C0, Y = C0;
      for (int j = 0; j < n; ++j)
        for (int i = j + 1; i < n; ++i) Y(i, j) = std::numeric_limits<double>::quiet_NaN();
      if (continuous) {
        SolveLyapunovTriangular(T, X, true);
        SolveLyapunovTriangular(T, Y, true);
      } else {
        SolveSteinTriangular(T, X, true);
        SolveSteinTriangular(T, Y, true);
      }
      ASSERT_TRUE(Y.allFinite()) << n;
      EXPECT_EQ(X, Y) << n;
    }
}

// Upper Cholesky factor R of Q + shift I, the way LyapunovSolver's PSD test leaves it.
Matrix ShiftedFactor(const Matrix& Q, double shift) {
  const int n = static_cast<int>(Q.rows());
  DisjointSets sets(n);
  for (int i = 1; i < n; ++i) sets.Unite(0, i);
  Matrix R;
  bool factored = false;
  EXPECT_TRUE(ShiftedCholeskyByComponents(Q, &sets, shift, &R, &factored));
  EXPECT_TRUE(factored);
  return R;
}

double RelativeResidual(bool continuous, const Matrix& A, const Matrix& Q, const Matrix& P) {
  const Matrix R = continuous ? Matrix(A * P + P * A.transpose() + Q)
                              : Matrix(A * P * A.transpose() - P + Q);
  return R.norm() / (A.norm() * A.norm() * P.norm() + P.norm() + Q.norm());
}

// The factor-based transformations (C from the Cholesky factor of Q + shift I, P from that of
// X + shift I): the same solution as the general route to rounding, for full-rank and
// rank-deficient PSD Q, with the factor in its own matrix, in the workspace itself, and with P
// overwriting Q.
TEST(BartelsStewart, FactorHintsGiveTheSameSolution) {
  for (bool continuous : {true, false})
    for (int n : {3, 40, 300})
      for (int rank : {n, std::max(1, n / 3)}) {
        const Matrix A = StableOfKind(continuous, n, 80);
        const RealSchurForm s = SchurFormOf(A);
        const Matrix Q = test::RandomPsd(n, rank, 81);
        const double shift = 64.0 * n * std::numeric_limits<double>::epsilon() *
                             Q.cwiseAbs().colwise().sum().maxCoeff();
        Matrix plain;
        BartelsStewartSolve(continuous, s.T, &s.U, Q, true, &plain);
        const double scale = plain.norm();

        // Factor in a matrix of its own.
        const Matrix R = ShiftedFactor(Q, shift);
        BartelsStewartHints hints;
        hints.q_factor = &R;
        hints.q_shift = shift;
        hints.solution_psd = true;
        Matrix P, work;
        BartelsStewartSolve(continuous, s.T, &s.U, Q, true, &P, &work, hints);
        EXPECT_EQ(P, P.transpose());
        EXPECT_LE((P - plain).norm(), 1e-11 * scale) << n << " rank " << rank;
        EXPECT_LE(RelativeResidual(continuous, A, Q, P), 1e-13) << n << " rank " << rank;
        // P is a covariance: its Cholesky factor with a rounding-level shift exists.
        Eigen::LLT<Matrix> llt(P + 1e-12 * scale * Matrix::Identity(n, n));
        EXPECT_EQ(llt.info(), Eigen::Success) << n << " rank " << rank;

        // Factor in the workspace (consumed), P overwriting Q.
        Matrix work2 = R, QP = Q;
        BartelsStewartHints in_work = hints;
        in_work.q_factor = &work2;
        BartelsStewartSolve(continuous, s.T, &s.U, QP, true, &QP, &work2, in_work);
        EXPECT_EQ(QP, P) << n << " rank " << rank;
      }
}

// solution_psd is only a hint: for an indefinite Q (indefinite P) the Cholesky factorization of
// X fails and the general route gives exactly the hint-free answer.
TEST(BartelsStewart, WrongPsdHintFallsBackToTheGeneralRoute) {
  for (bool continuous : {true, false})
    for (int n : {4, 60, 200}) {
      const Matrix A = StableOfKind(continuous, n, 90);
      const RealSchurForm s = SchurFormOf(A);
      Matrix Q = test::RandomPsd(n, n, 91);
      Q.diagonal().array() -= 2.0 * Q.diagonal().maxCoeff();  // clearly indefinite
      Matrix plain, P, work;
      BartelsStewartSolve(continuous, s.T, &s.U, Q, true, &plain);
      BartelsStewartHints hints;
      hints.solution_psd = true;
      BartelsStewartSolve(continuous, s.T, &s.U, Q, true, &P, &work, hints);
      EXPECT_EQ(P, plain) << n;
      EXPECT_LE(RelativeResidual(continuous, A, Q, P), 1e-13) << n;
    }
}

}  // namespace
}  // namespace covprop::internal
