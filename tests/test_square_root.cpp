// Square-root propagation: S S^T equals the standard recursion to rounding, singular Qd,
// block-sparse Phi, PSD preservation, the Qd square root itself, and error paths.

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <stdexcept>

#include "covprop/solvers/square_root.hpp"
#include "test_support.hpp"

#include "allocation_counter.hpp"

extern "C" void openblas_set_num_threads(int);  // the project links OpenBLAS (BLA_VENDOR)

using covprop::test::AllocationsDuring;

namespace covprop {
namespace {

using test::RandomNormal;
using test::RandomPsd;

Matrix Standard(const Matrix& Phi, const Matrix& Qd, Matrix P, int steps) {
  for (int k = 0; k < steps; ++k) P = (Phi * P * Phi.transpose() + Qd).eval();
  return P;
}

TEST(CovarianceSquareRoot, ReconstructsFullAndSingular) {
  const Matrix Q = RandomPsd(6, 6, 1);
  const SquareRootFactor f = CovarianceSquareRoot(Q);
  EXPECT_EQ(f.L.cols(), 6);
  EXPECT_LE((f.L * f.L.transpose() - Q).norm() / Q.norm(), 1e-14);
  const Matrix Q2 = RandomPsd(6, 2, 2);  // rank 2
  const SquareRootFactor f2 = CovarianceSquareRoot(Q2);
  EXPECT_EQ(f2.L.cols(), 2);
  EXPECT_LE((f2.L * f2.L.transpose() - Q2).norm() / Q2.norm(), 1e-14);
  EXPECT_EQ(CovarianceSquareRoot(Matrix::Zero(3, 3)).L.cols(), 0);
  Matrix indefinite = Matrix::Identity(2, 2);
  indefinite(1, 1) = -1.0;
  EXPECT_THROW(CovarianceSquareRoot(indefinite), std::invalid_argument);
  Matrix asym = Matrix::Identity(2, 2);
  asym(0, 1) = 0.1;
  EXPECT_THROW(CovarianceSquareRoot(asym), std::invalid_argument);
  EXPECT_THROW(CovarianceSquareRoot(Matrix::Zero(2, 3)), std::invalid_argument);
}

TEST(SquareRoot, EqualsStandardForm) {
  for (unsigned seed = 0; seed < 10; ++seed) {
    const Eigen::Index n = 4 + seed;
    const Matrix Phi = test::RandomStableDiscrete(n, seed, 0.95);
    const Matrix Qd = RandomPsd(n, 1 + seed % 3, seed + 10);  // singular Qd
    const Matrix S0 = RandomNormal(n, 2, seed + 20);          // rank-2 P0, S n x 2
    Matrix S = S0;
    const PropagationSummary s = PropagateSquareRoot(Phi, Qd, &S, 30);
    ASSERT_EQ(s.status, Status::kSuccess);
    EXPECT_EQ(s.method, PropagationMethod::kSquareRoot);
    EXPECT_EQ(S.rows(), n);
    EXPECT_EQ(S.cols(), n);
    EXPECT_TRUE(Matrix(S.triangularView<Eigen::StrictlyUpper>()).isZero(0.0));
    const Matrix ref = Standard(Phi, Qd, S0 * S0.transpose(), 30);
    EXPECT_LE((S * S.transpose() - ref).norm() / ref.norm(), 1e-13) << seed;
  }
}

TEST(SquareRoot, BlockSparsePhiAndZeroQd) {
  const BlockPartition part({3, 4});
  Matrix Phi = Matrix::Zero(7, 7);
  Phi.topRows(3) = RandomNormal(3, 7, 3) * 0.2;
  Phi.block(3, 3, 4, 4).diagonal() << 1.0, 0.9, 0.8, 0.7;
  const Matrix Qd = Matrix::Zero(7, 7);
  SquareRootPropagator prop;
  prop.Prepare(BlockSparseMatrix::FromDense(Phi, part), Qd);
  Matrix S = Matrix::Identity(7, 7);
  ASSERT_EQ(prop.Propagate(&S, 12).status, Status::kSuccess);
  const Matrix ref = Standard(Phi, Qd, Matrix::Identity(7, 7), 12);
  EXPECT_LE((S * S.transpose() - ref).norm() / ref.norm(), 1e-13);
}

TEST(SquareRoot, StepsAllocateNothingOnceTheFactorIsSquare) {
  // OpenBLAS's multi-threaded dgemm allocates its own job queue per call (inside OpenBLAS, not
  // this library): count with one BLAS thread.
  openblas_set_num_threads(1);
  for (const Eigen::Index n : {6, 70}) {  // 70: Eigen's blocked Householder QR
    const Matrix Phi = test::RandomStableDiscrete(n, 3, 0.9);
    const Matrix Qd = RandomPsd(n, 2, 4);
    SquareRootPropagator prop;
    prop.Prepare(Phi, Qd);
    Matrix S = RandomNormal(n, 3, 5);  // n x 3 on entry: the first steps may allocate
    prop.Propagate(&S, 2);
    ASSERT_EQ(S.cols(), n);
    const Matrix S0 = S;
    PropagationSummary s;
    const long with_loop = AllocationsDuring([&] { s = prop.Propagate(&S, 20); });
    // A zero-step call does everything but the loop (summary strings, checks).
    const long without_loop = AllocationsDuring([&] { prop.Propagate(&S, 0); });
    EXPECT_EQ(with_loop, without_loop) << n;
    ASSERT_EQ(s.status, Status::kSuccess);
    const Matrix ref = Standard(Phi, Qd, S0 * S0.transpose(), 20);
    EXPECT_LE((S * S.transpose() - ref).norm() / ref.norm(), 1e-13) << n;
  }
}

TEST(SquareRoot, ErrorPaths) {
  SquareRootPropagator prop;
  Matrix S = Matrix::Identity(2, 2);
  EXPECT_THROW(prop.Propagate(&S, 1), std::invalid_argument);
  EXPECT_THROW(prop.Prepare(Matrix::Identity(2, 2), Matrix::Identity(3, 3)), std::invalid_argument);
  Matrix nan = Matrix::Identity(2, 2);
  nan(0, 0) = std::nan("");
  EXPECT_THROW(prop.Prepare(nan, Matrix::Identity(2, 2)), std::invalid_argument);
  prop.Prepare(Matrix::Identity(2, 2), Matrix::Identity(2, 2));
  Matrix wrong = Matrix::Identity(3, 3);
  EXPECT_THROW(prop.Propagate(&wrong, 1), std::invalid_argument);
  EXPECT_THROW(prop.Propagate(&S, -1), std::invalid_argument);
  Matrix big = Matrix::Identity(2, 2) * 1e200;
  prop.Prepare(big, Matrix::Identity(2, 2));
  const PropagationSummary s = prop.Propagate(&S, 5);
  EXPECT_EQ(s.status, Status::kOverflow);
  EXPECT_TRUE(S.allFinite());
}

}  // namespace
}  // namespace covprop
