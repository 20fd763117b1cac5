// The sparse shifted solves of low-rank ADI (solvers/internal/lr_shifted_solver.hpp) directly:
// solve residuals of (alpha A + beta E) X = R for real and complex beta, with and without E,
// the CHOLMOD path (symmetric definite, either sign) against the UMFPACK path, the fallback
// from CHOLMOD to LU when CHOLMOD refuses a matrix, and exactly or numerically singular
// combinations reported as Status::kSingular (the rcond floor). Also the two dense kernels
// of the low-rank solvers: the panelled sparse times dense product (bitwise equal to Eigen's)
// and the Householder triangle of the exact residuals; Wachspress's shifts (and that the
// solver uses them for a symmetric pencil).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/QR>
#include <Eigen/SparseCore>

#include "covprop/solvers/internal/lr_qr.hpp"
#include "covprop/solvers/internal/lr_shifted_solver.hpp"
#include "covprop/solvers/internal/lr_sparse_product.hpp"
#include "covprop/solvers/internal/penzl_shifts.hpp"
#include "covprop/solvers/low_rank.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using internal::LrFactor;
using internal::LrShiftedSystem;
using Sparse = Eigen::SparseMatrix<double>;
using Complex = std::complex<double>;
using Triplets = std::vector<Eigen::Triplet<double>>;

Sparse FromTriplets(Eigen::Index n, const Triplets& t) {
  Sparse M(n, n);
  M.setFromTriplets(t.begin(), t.end());
  M.makeCompressed();
  return M;
}

// 1-D convection-diffusion on N points: tridiag(d + c, -2 d, d - c); symmetric for c = 0
// (then negative definite).
Sparse ConvectionDiffusion(int N, double c) {
  const double d = 1.0 * (N + 1) * (N + 1);
  Triplets t;
  for (int i = 0; i < N; ++i) {
    t.emplace_back(i, i, -2.0 * d);
    if (i > 0) t.emplace_back(i, i - 1, d + c);
    if (i + 1 < N) t.emplace_back(i, i + 1, d - c);
  }
  return FromTriplets(N, t);
}

// Mass matrix tridiag(1, 4, 1) / 6 (symmetric positive definite), with a pattern that differs
// from A's where `extra` adds a far coupling (the union pattern then matters).
Sparse Mass(int N, bool extra) {
  Triplets t;
  for (int i = 0; i < N; ++i) {
    t.emplace_back(i, i, 4.0 / 6.0);
    if (i > 0) t.emplace_back(i, i - 1, 1.0 / 6.0);
    if (i + 1 < N) t.emplace_back(i, i + 1, 1.0 / 6.0);
  }
  if (extra) {
    t.emplace_back(0, N - 1, 0.05);
    t.emplace_back(N - 1, 0, 0.05);
  }
  return FromTriplets(N, t);
}

Sparse Identity(Eigen::Index n) {
  Sparse I(n, n);
  I.setIdentity();
  return I;
}

// ||M X - R|| / (||M|| ||X|| + ||R||) for the dense M = alpha A + beta E.
double RealResidual(const Sparse& A, const Sparse& E, double alpha, double beta, const Matrix& X,
                    const Matrix& R) {
  const Matrix M = alpha * Matrix(A) + beta * Matrix(E);
  return (M * X - R).norm() / (M.norm() * X.norm() + R.norm());
}

double ComplexResidual(const Sparse& A, const Sparse& E, double alpha, Complex beta,
                       const Eigen::MatrixXcd& X, const Matrix& R) {
  const Eigen::MatrixXcd M =
      alpha * Matrix(A).cast<Complex>() + beta * Matrix(E).cast<Complex>();
  return (M * X - R.cast<Complex>()).norm() / (M.norm() * X.norm() + R.norm());
}

constexpr double kTol = 1e-14;

TEST(LowRankFactor, RealShiftsNonsymmetricWithAndWithoutE) {
  const int N = 40;
  const Sparse A = ConvectionDiffusion(N, 300.0);
  const Sparse E = Mass(N, true);
  const Matrix R = test::RandomNormal(N, 3, 1);
  for (bool with_e : {false, true}) {
    LrShiftedSystem sys(A, with_e ? &E : nullptr, false, true);
    const Sparse& Eref = with_e ? E : Identity(N);
    for (double p : {-1.0, -250.0, -7000.0}) {
      std::unique_ptr<LrFactor> f;
      std::string message;
      ASSERT_EQ(sys.Factor(1.0, p, &f, &message), Status::kSuccess) << message;
      EXPECT_FALSE(f->is_complex());
      EXPECT_FALSE(f->is_cholesky());
      Matrix X;
      f->Solve(R, &X);
      ASSERT_EQ(X.rows(), N);
      ASSERT_EQ(X.cols(), 3);
      EXPECT_LE(RealResidual(A, Eref, 1.0, p, X, R), kTol) << "p " << p << " E " << with_e;
    }
    // alpha = 0: E alone (Penzl's E^{-1} A operator); beta = 0: A alone.
    std::unique_ptr<LrFactor> fe, fa;
    std::string message;
    ASSERT_EQ(sys.Factor(0.0, 1.0, &fe, &message), Status::kSuccess) << message;
    ASSERT_EQ(sys.Factor(1.0, 0.0, &fa, &message), Status::kSuccess) << message;
    Matrix X;
    fe->Solve(R, &X);
    EXPECT_LE(RealResidual(A, Eref, 0.0, 1.0, X, R), kTol);
    fa->Solve(R, &X);
    EXPECT_LE(RealResidual(A, Eref, 1.0, 0.0, X, R), kTol);
    EXPECT_EQ(sys.Used(), "umfpack");  // not symmetric: LU only
  }
}

TEST(LowRankFactor, ComplexShifts) {
  const int N = 30;
  const Sparse A = ConvectionDiffusion(N, 500.0);
  const Sparse E = Mass(N, true);
  const Matrix R = test::RandomNormal(N, 2, 2);
  for (bool with_e : {false, true}) {
    LrShiftedSystem sys(A, with_e ? &E : nullptr, false, true);
    const Sparse& Eref = with_e ? E : Identity(N);
    for (Complex p : {Complex(-10.0, 300.0), Complex(-2000.0, -50.0), Complex(-1.0, 1e-3)}) {
      std::unique_ptr<LrFactor> f;
      std::string message;
      ASSERT_EQ(sys.Factor(1.0, p, &f, &message), Status::kSuccess) << message;
      EXPECT_TRUE(f->is_complex());
      EXPECT_FALSE(f->is_cholesky());
      Eigen::MatrixXcd X;
      f->Solve(R, &X);
      ASSERT_EQ(X.rows(), N);
      ASSERT_EQ(X.cols(), 2);
      EXPECT_LE(ComplexResidual(A, Eref, 1.0, p, X, R), kTol) << p;
      // A real solve with a complex factor is a protocol error.
      Matrix Xr;
      EXPECT_THROW(f->Solve(R, &Xr), std::logic_error);
    }
  }
}

TEST(LowRankFactor, CholmodAndUmfpackAgreeOnSymmetricDefiniteShifts) {
  const int N = 50;
  const Sparse A = ConvectionDiffusion(N, 0.0);  // symmetric negative definite
  const Sparse E = Mass(N, false);
  const Matrix R = test::RandomNormal(N, 4, 3);
  LrShiftedSystem chol(A, &E, true, true);
  LrShiftedSystem lu(A, &E, true, false);
  // A + p E for p < 0 is negative definite (factored as -(A + p E)); alpha = 0, beta = 1 gives
  // the positive definite E.
  const std::vector<std::pair<double, double>> combos = {{1.0, -3.0}, {1.0, -1e4}, {0.0, 1.0}};
  for (const auto& [alpha, beta] : combos) {
    std::unique_ptr<LrFactor> fc, fu;
    std::string message;
    ASSERT_EQ(chol.Factor(alpha, beta, &fc, &message), Status::kSuccess) << message;
    ASSERT_EQ(lu.Factor(alpha, beta, &fu, &message), Status::kSuccess) << message;
    EXPECT_TRUE(fc->is_cholesky());
    EXPECT_FALSE(fu->is_cholesky());
    Matrix Xc, Xu;
    fc->Solve(R, &Xc);
    fu->Solve(R, &Xu);
    EXPECT_LE(RealResidual(A, E, alpha, beta, Xc, R), kTol) << alpha << " " << beta;
    EXPECT_LE(RealResidual(A, E, alpha, beta, Xu, R), kTol) << alpha << " " << beta;
    EXPECT_LE((Xc - Xu).norm(), 1e-12 * Xu.norm()) << alpha << " " << beta;
    // The CHOLMOD factor is real only.
    Eigen::MatrixXcd Xz;
    EXPECT_THROW(fc->Solve(R, &Xz), std::logic_error);
  }
  EXPECT_EQ(chol.Used(), "cholmod");
  EXPECT_EQ(lu.Used(), "umfpack");
}

TEST(LowRankFactor, IndefiniteCombinationIsSolved) {
  // A + p E with p inside the spectrum of -E^{-1} A is symmetric indefinite (CHOLMOD's
  // simplicial LDL^T takes it; never the case for ADI shifts of a stable pencil): still solved
  // to rounding.
  const int N = 30;
  const Sparse A = ConvectionDiffusion(N, 0.0);
  const Sparse E = Mass(N, false);
  const Matrix R = test::RandomNormal(N, 2, 4);
  const double inside = 1500.0;  // between the smallest (~10) and largest (~1e4) of -E^-1 A
  for (bool cholesky : {false, true}) {
    LrShiftedSystem sys(A, &E, true, cholesky);
    std::unique_ptr<LrFactor> f;
    std::string message;
    ASSERT_EQ(sys.Factor(1.0, inside, &f, &message), Status::kSuccess) << message;
    Matrix X;
    f->Solve(R, &X);
    EXPECT_LE(RealResidual(A, E, 1.0, inside, X, R), 1e-13) << cholesky;
  }
}

TEST(LowRankFactor, FailedCholeskyFallsBackToLu) {
  // [0 1; 1 0] + 2 I is definite (CHOLMOD); [0 1; 1 0] itself is nonsingular but has a zero
  // pivot, which CHOLMOD refuses: UMFPACK solves it, and later shifts stay with UMFPACK.
  const Sparse A = FromTriplets(2, {{0, 1, 1.0}, {1, 0, 1.0}});
  const Sparse I = Identity(2);
  const Matrix R = (Matrix(2, 1) << 1.0, -2.0).finished();
  LrShiftedSystem sys(A, nullptr, true, true);
  std::unique_ptr<LrFactor> f;
  std::string message;
  ASSERT_EQ(sys.Factor(1.0, 2.0, &f, &message), Status::kSuccess) << message;
  EXPECT_TRUE(f->is_cholesky());
  EXPECT_EQ(sys.Used(), "cholmod");
  ASSERT_EQ(sys.Factor(1.0, 0.0, &f, &message), Status::kSuccess) << message;
  EXPECT_FALSE(f->is_cholesky());
  Matrix X;
  f->Solve(R, &X);
  EXPECT_LE(RealResidual(A, I, 1.0, 0.0, X, R), kTol);
  EXPECT_NEAR(X(0), -2.0, 1e-15);  // [0 1; 1 0] swaps the entries
  EXPECT_NEAR(X(1), 1.0, 1e-15);
  ASSERT_EQ(sys.Factor(1.0, 2.0, &f, &message), Status::kSuccess) << message;
  EXPECT_FALSE(f->is_cholesky());
  EXPECT_EQ(sys.Used(), "cholmod+umfpack");
}

TEST(LowRankFactor, SingularCombinationsAreReported) {
  // A = diag(-1, -2, ..., -6) with E = I: A + 2 I is exactly singular (real LU path, and the
  // symmetric system's CHOLMOD attempt fails over to LU, which finds it singular).
  Triplets t;
  for (int i = 0; i < 6; ++i) t.emplace_back(i, i, -(i + 1.0));
  const Sparse D = FromTriplets(6, t);
  for (bool symmetric : {false, true}) {
    LrShiftedSystem sys(D, nullptr, symmetric, true);
    std::unique_ptr<LrFactor> f;
    std::string message;
    EXPECT_EQ(sys.Factor(1.0, 2.0, &f, &message), Status::kSingular) << symmetric;
    EXPECT_NE(message.find("singular"), std::string::npos) << message;
    EXPECT_EQ(f, nullptr);
    // A nearby shift is fine.
    EXPECT_EQ(sys.Factor(1.0, 2.5, &f, &message), Status::kSuccess) << message;
  }

  // Complex: the rotation block [-1 2; -2 -1] has eigenvalues -1 +- 2i, so A + (1 - 2i) I is
  // singular.
  Sparse rot = FromTriplets(2, {{0, 0, -1.0}, {0, 1, 2.0}, {1, 0, -2.0}, {1, 1, -1.0}});
  LrShiftedSystem csys(rot, nullptr, false, true);
  std::unique_ptr<LrFactor> f;
  std::string message;
  EXPECT_EQ(csys.Factor(1.0, Complex(1.0, -2.0), &f, &message), Status::kSingular);
  EXPECT_NE(message.find("singular"), std::string::npos) << message;
  EXPECT_EQ(csys.Factor(1.0, Complex(1.0, -1.0), &f, &message), Status::kSuccess) << message;

  // Numerically singular on the CHOLMOD path: definite, but with reciprocal condition 1e-20.
  const Sparse tiny = FromTriplets(2, {{0, 0, -1.0}, {1, 1, -1e-20}});
  LrShiftedSystem tsys(tiny, nullptr, true, true);
  EXPECT_EQ(tsys.Factor(1.0, 0.0, &f, &message), Status::kSingular);
  EXPECT_NE(message.find("CHOLMOD"), std::string::npos) << message;
}

TEST(LowRankFactor, ConditionFloorIsTheSingularityThreshold) {
  // [-1 -1; -1 -1 - 2^-50] is negative definite with reciprocal condition ~ 2^-52 (on either
  // path, also after UMFPACK's row scaling): singular for the default floor 1e-14, accepted with
  // a floor of 0. Every reciprocal condition estimate is at most 1: a floor above 1 calls even
  // -I singular.
  const double tiny = std::ldexp(1.0, -50);
  const Sparse D = FromTriplets(2, {{0, 0, -1.0}, {0, 1, -1.0}, {1, 0, -1.0}, {1, 1, -1.0 - tiny}});
  const Sparse Z = FromTriplets(2, {});
  for (bool cholesky : {false, true}) {
    LrShiftedSystem sys(D, nullptr, true, cholesky);
    std::unique_ptr<LrFactor> f;
    std::string message;
    EXPECT_EQ(sys.Factor(1.0, 0.0, &f, &message), Status::kSingular) << cholesky;
    ASSERT_EQ(sys.Factor(1.0, 0.0, &f, &message, 0.0), Status::kSuccess) << message;
    EXPECT_EQ(f->is_cholesky(), cholesky);
    LrShiftedSystem identity(Z, nullptr, true, cholesky);
    EXPECT_EQ(identity.Factor(0.0, -1.0, &f, &message), Status::kSuccess) << message;
    EXPECT_EQ(identity.Factor(0.0, -1.0, &f, &message, 1.5), Status::kSingular) << cholesky;
  }
}

// A random sparse n x n' matrix with about `per_col` entries per column (some duplicates
// summed, some columns empty), and a CSC layout that Eigen's product and the kernel both read.
Sparse RandomSparse(Eigen::Index rows, Eigen::Index cols, int per_col, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_int_distribution<Eigen::Index> row(0, rows - 1);
  std::uniform_int_distribution<int> count(0, 2 * per_col);
  std::normal_distribution<double> value;
  Triplets t;
  for (Eigen::Index j = 0; j < cols; ++j)
    for (int k = count(gen); k > 0; --k) t.emplace_back(row(gen), j, value(gen));
  Sparse M(rows, cols);
  M.setFromTriplets(t.begin(), t.end());
  M.makeCompressed();
  return M;
}

TEST(LowRankProduct, BitwiseEqualToEigenForEveryPanelWidth) {
  const Sparse S = RandomSparse(57, 43, 4, 7);
  for (Eigen::Index k : {1, 2, 3, 5, 7, 8, 9, 15, 16, 17, 23}) {
    Matrix X = Matrix::Random(43, k);
    const Matrix expected = S * X;
    Matrix Y(57, k);
    internal::lr::SparseTimesDense(S, X, Y);
    EXPECT_EQ((Y - expected).cwiseAbs().maxCoeff(), 0.0) << "k = " << k;
  }
}

TEST(LowRankProduct, WritesIntoAColumnBlockAndHandlesUncompressedInput) {
  Sparse S = RandomSparse(30, 30, 3, 11);
  const Matrix X = Matrix::Random(30, 10);
  Matrix U = Matrix::Constant(30, 14, 7.0);
  internal::lr::SparseTimesDense(S, X, U.middleCols(2, 10));
  EXPECT_EQ((U.middleCols(2, 10) - S * X).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_TRUE((U.leftCols(2).array() == 7.0).all());   // untouched around the block
  EXPECT_TRUE((U.rightCols(2).array() == 7.0).all());
  S.reserve(Eigen::VectorXi::Constant(30, 1));  // uncompressed now (Eigen's product is used)
  S.coeffRef(29, 0) += 2.0;
  ASSERT_FALSE(S.isCompressed());
  Matrix Y(30, 10);
  internal::lr::SparseTimesDense(S, X, Y);
  EXPECT_LE((Y - Matrix(S * X)).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(LowRankQr, TriangleReproducesAKnownFactor) {
  // U = Q0 R0 with Q0 orthonormal and R0 upper triangular: T = D R0 with D = diag(+-1).
  const Eigen::Index n = 200, c = 90;
  const Matrix Q0 = Eigen::HouseholderQR<Matrix>(Matrix::Random(n, c)).householderQ() *
                    Matrix::Identity(n, c);
  Matrix R0 = Matrix(Matrix::Random(c, c).triangularView<Eigen::Upper>());
  R0.diagonal() = R0.diagonal().cwiseAbs().array() + 1.0;
  Matrix U = Q0 * R0, T;
  ASSERT_TRUE(internal::lr::HouseholderTriangle(&U, &T));
  ASSERT_EQ(T.rows(), c);
  ASSERT_EQ(T.cols(), c);
  EXPECT_TRUE(Matrix(T.triangularView<Eigen::StrictlyLower>()).isZero(0.0));
  const Matrix D = T.diagonal().cwiseSign().asDiagonal();
  EXPECT_LE((D * T - R0).norm(), 1e-13 * R0.norm());
}

TEST(LowRankQr, WideMatrixGivesTheUpperTrapezoid) {
  // c > n: T is c x c with rows beyond n zero, and T^T T = U^T U.
  const Matrix U0 = Matrix::Random(5, 9);
  Matrix U = U0, T;
  ASSERT_TRUE(internal::lr::HouseholderTriangle(&U, &T));
  ASSERT_EQ(T.rows(), 9);
  EXPECT_TRUE(T.bottomRows(4).isZero(0.0));
  EXPECT_LE((T.transpose() * T - U0.transpose() * U0).norm(), 1e-13 * U0.squaredNorm());
}

// max over [a, b] (log grid) of prod_j |(t + p_j)/(t - p_j)|, the ADI damping of a real spectrum.
double WorstDamping(const std::vector<double>& shifts, double a, double b) {
  double worst = 0.0;
  for (int i = 0; i <= 4000; ++i) {
    const double t = a * std::pow(b / a, i / 4000.0);
    double r = 1.0;
    for (double p : shifts) r *= std::abs((t + p) / (t - p));
    worst = std::max(worst, r);
  }
  return worst;
}

TEST(LowRankShifts, WachspressClosedFormsAndSymmetry) {
  using internal::penzl::WachspressShifts;
  const double a = 1.8e-5, b = 152.0;
  // One shift: the geometric mean; the set is invariant under t -> a b / t. (The AGM route
  // loses digits for a/b = 1e-7, where dn is small: 1e-10 relative, ample for shifts.)
  const std::vector<double> one = WachspressShifts(a, b, 1);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_NEAR(one[0], -std::sqrt(a * b), 1e-9 * std::sqrt(a * b));
  const std::vector<double> ten = WachspressShifts(a, b, 10);
  ASSERT_EQ(ten.size(), 10u);
  for (size_t j = 0; j < ten.size(); ++j) {
    EXPECT_LT(ten[j], 0.0);
    EXPECT_GE(-ten[j], a);
    EXPECT_LE(-ten[j], b);
    if (j > 0) EXPECT_GT(-ten[j], -ten[j - 1]);  // ascending in modulus
    EXPECT_NEAR(ten[j] * ten[9 - j], a * b, 1e-9 * a * b) << j;
  }
  // A point spectrum: one shift on it; bad intervals give none.
  const std::vector<double> point = WachspressShifts(3.0, 3.0, 4);
  ASSERT_EQ(point.size(), 1u);
  EXPECT_DOUBLE_EQ(point[0], -3.0);
  EXPECT_TRUE(WachspressShifts(0.0, 1.0, 4).empty());
  EXPECT_TRUE(WachspressShifts(2.0, 1.0, 4).empty());
}

TEST(LowRankShifts, WachspressIsTheMinMaxChoice) {
  using internal::penzl::WachspressShifts;
  const double a = 1e-3, b = 1e3;
  const int J = 6;
  const std::vector<double> w = WachspressShifts(a, b, J);
  ASSERT_EQ(static_cast<int>(w.size()), J);
  const double best = WorstDamping(w, a, b);
  // Log-spaced shifts and perturbed Wachspress sets damp the worst point less.
  std::vector<double> logs;
  for (int j = 0; j < J; ++j) logs.push_back(-a * std::pow(b / a, j / (J - 1.0)));
  EXPECT_LT(best, WorstDamping(logs, a, b));
  for (int j = 0; j < J; ++j) {
    std::vector<double> moved = w;
    moved[j] *= 1.05;
    EXPECT_LT(best, WorstDamping(moved, a, b)) << j;
  }
  // The known size of the optimum for b/a >> 1: about 2 exp(-pi^2 J / (2 ln(4 b / a))).
  const double predicted = 2.0 * std::exp(-M_PI * M_PI * J / (2.0 * std::log(4.0 * b / a)));
  EXPECT_NEAR(best, predicted, 0.01 * predicted);
}

TEST(LowRankShifts, ArnoldiSettleStopsOnceTheLargestRitzValueIsConverged) {
  // Symmetric operator diag(d) with known ends, d in [1, 1000] and a gap at the top: with
  // `settle` the run stops early, its largest Ritz value close to the largest eigenvalue
  // (Ritz values of a symmetric operator lie inside its spectrum, so from below); without it
  // every step is taken.
  const int n = 300;
  Vector d(n);
  for (int i = 0; i < n; ++i) d(i) = 1.0 + 899.0 * i / (n - 2.0);
  d(n - 1) = 1000.0;
  auto op = [&](const Vector& v) -> Vector { return d.cwiseProduct(v); };
  const Vector start = Vector::Ones(n);
  const auto full = internal::penzl::ArnoldiRitz(op, start, 40);
  const auto early = internal::penzl::ArnoldiRitz(op, start, 40, 1e-3);
  EXPECT_EQ(full.size(), 40u);
  EXPECT_GE(early.size(), 6u);
  EXPECT_LT(early.size(), full.size());
  double top = 0.0;
  for (const Complex& z : early) {
    EXPECT_LE(std::abs(z.imag()), 1e-9 * 1000.0);
    top = std::max(top, z.real());
  }
  EXPECT_LE(top, 1000.0 * (1.0 + 1e-12));
  EXPECT_GE(top, 1000.0 * (1.0 - 1e-2));
}

TEST(LowRankShifts, SymmetricPencilsUseWachspressShiftsAndConverge) {
  // A X E + E X A + B B^T = 0 with the symmetric 1-D diffusion pencil: the shifts the solver
  // cycles are Wachspress's for its Ritz range, and the exact residual meets the tolerance.
  const int N = 400;
  const Sparse A = ConvectionDiffusion(N, 0.0), E = Mass(N, false);
  Matrix B = Matrix::Zero(N, 2);
  B(N / 3, 0) = 1.0;
  B.col(1).setConstant(0.1);
  Matrix Z;
  const LowRankSummary s =
      SolveLowRankLyapunov(EquationKind::kContinuous, A, B, &Z, LowRankOptions{}, &E);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  ASSERT_TRUE(s.symmetric);
  double a = 1e300, b = 0.0;
  for (const Complex& z : s.ritz_values) {
    a = std::min(a, -z.real());
    b = std::max(b, -z.real());
  }
  const std::vector<double> w = internal::penzl::WachspressShifts(a, b, 10);
  ASSERT_EQ(w.size(), 10u);
  ASSERT_GE(s.shifts.size(), w.size());
  for (size_t j = 0; j < w.size(); ++j) {
    EXPECT_EQ(s.shifts[j].real(), w[j]) << j;
    EXPECT_EQ(s.shifts[j].imag(), 0.0) << j;
  }
  EXPECT_TRUE(s.exact_residual);
  EXPECT_LE(s.rhs_relative_residual, 1e-10);
  EXPECT_LE(LowRankResidualNorm(EquationKind::kContinuous, A, B, Z, &E),
            1e-10 * (B.transpose() * B).norm());
}

}  // namespace
}  // namespace covprop
