// Double-double residuals against a __float128 reference (113-bit significand).
#include <gtest/gtest.h>

#include <cmath>

#include "covprop/core/extended_precision.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using Quad = __float128;
using QMatrix = Eigen::Matrix<Quad, Eigen::Dynamic, Eigen::Dynamic>;

QMatrix ToQuad(const Matrix& M) {
  QMatrix Q(M.rows(), M.cols());
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i) Q(i, j) = M(i, j);
  return Q;
}

QMatrix Mul(const QMatrix& A, const QMatrix& B) {
  QMatrix C = QMatrix::Zero(A.rows(), B.cols());
  for (Eigen::Index j = 0; j < B.cols(); ++j)
    for (Eigen::Index k = 0; k < A.cols(); ++k)
      for (Eigen::Index i = 0; i < A.rows(); ++i) C(i, j) += A(i, k) * B(k, j);
  return C;
}

double MaxAbsDiff(const Matrix& R, const QMatrix& ref) {
  double worst = 0;
  for (Eigen::Index j = 0; j < R.cols(); ++j)
    for (Eigen::Index i = 0; i < R.rows(); ++i) {
      const Quad d = static_cast<Quad>(R(i, j)) - ref(i, j);
      worst = std::max(worst, std::abs(static_cast<double>(d)));
    }
  return worst;
}

double MaxAbs(const QMatrix& M) {
  double worst = 0;
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i)
      worst = std::max(worst, std::abs(static_cast<double>(M(i, j))));
  return worst;
}

// A nearly exact solution: the residual is pure cancellation, which plain double gets wrong.
struct Problem {
  Matrix A, P, Q, E;
};

Problem NearlySolved(int n, unsigned seed, bool discrete) {
  Problem p;
  p.A = discrete ? test::RandomStableDiscrete(n, seed, 0.8) : test::RandomStableContinuous(n, seed);
  p.P = test::RandomPsd(n, n, seed + 1);
  p.E = Matrix::Identity(n, n) + 0.2 * test::RandomNormal(n, n, seed + 2) / std::sqrt(n);
  p.Q = discrete ? Matrix(p.P - p.A * p.P * p.A.transpose())
                 : Matrix(-(p.A * p.P + p.P * p.A.transpose()));
  return p;
}

TEST(ExtendedPrecision, ContinuousResidualMatchesQuadReference) {
  for (int n : {1, 4, 37, 90}) {
    const Problem p = NearlySolved(n, 10 + n, false);
    const QMatrix A = ToQuad(p.A), P = ToQuad(p.P), Q = ToQuad(p.Q);
    const QMatrix ref = Mul(A, P) + Mul(P, QMatrix(A.transpose())) + Q;
    const Matrix R = ContinuousResidualExtended(p.A, p.P, p.Q);
    const double scale = p.A.norm() * p.P.norm();
    // dd keeps ~2^-104 relative to the terms; the result itself is rounded once.
    EXPECT_LE(MaxAbsDiff(R, ref), 1e-28 * scale + 2.3e-16 * MaxAbs(ref)) << n;
    // Plain double is far worse on the same cancellation (sanity check of the test).
    const Matrix Rd = p.A * p.P + p.P * p.A.transpose() + p.Q;
    if (n > 1) EXPECT_GT(MaxAbsDiff(Rd, ref), 1e3 * MaxAbsDiff(R, ref)) << n;
  }
}

TEST(ExtendedPrecision, GeneralizedAndDiscreteResiduals) {
  for (int n : {3, 41}) {
    const Problem p = NearlySolved(n, 20 + n, true);
    const QMatrix A = ToQuad(p.A), P = ToQuad(p.P), Q = ToQuad(p.Q), E = ToQuad(p.E);
    const QMatrix At = A.transpose(), Et = E.transpose();
    const double scale = p.A.norm() * p.P.norm() * p.E.norm() * p.E.norm();

    QMatrix ref = Mul(Mul(A, P), At) - P + Q;
    Matrix R = DiscreteResidualExtended(p.A, p.P, p.Q);
    EXPECT_LE(MaxAbsDiff(R, ref), 1e-28 * scale + 2.3e-16 * MaxAbs(ref));

    ref = Mul(Mul(A, P), At) - Mul(Mul(E, P), Et) + Q;
    R = DiscreteResidualExtended(p.A, p.P, p.Q, &p.E);
    EXPECT_LE(MaxAbsDiff(R, ref), 1e-28 * scale + 2.3e-16 * MaxAbs(ref));

    ref = Mul(Mul(A, P), Et) + Mul(Mul(E, P), At) + Q;
    R = ContinuousResidualExtended(p.A, p.P, p.Q, &p.E);
    EXPECT_LE(MaxAbsDiff(R, ref), 1e-28 * scale + 2.3e-16 * MaxAbs(ref));
  }
}

TEST(ExtendedPrecision, ProductHiLoIsTheExactProductToDoubleDouble) {
  const Matrix A = test::RandomNormal(13, 29, 1), B = test::RandomNormal(29, 7, 2);
  Matrix hi, lo;
  ProductExtended(A, B, &hi, &lo);
  const QMatrix ref = Mul(ToQuad(A), ToQuad(B));
  for (Eigen::Index j = 0; j < hi.cols(); ++j)
    for (Eigen::Index i = 0; i < hi.rows(); ++i) {
      const Quad v = static_cast<Quad>(hi(i, j)) + static_cast<Quad>(lo(i, j));
      EXPECT_LE(std::abs(static_cast<double>(v - ref(i, j))), 1e-28);
      EXPECT_LE(std::abs(lo(i, j)), 1.2e-16 * std::abs(hi(i, j)) + 1e-300);
    }
}

TEST(ExtendedPrecision, DimensionMismatchThrows) {
  const Matrix A = Matrix::Identity(3, 3), P = Matrix::Identity(2, 2);
  EXPECT_THROW(ContinuousResidualExtended(A, P, A), std::invalid_argument);
  EXPECT_THROW(DiscreteResidualExtended(A, A, P), std::invalid_argument);
  EXPECT_THROW(DiscreteResidualExtended(A, A, A, &P), std::invalid_argument);
}

}  // namespace
}  // namespace covprop
