// Block-triangular (BTF) steady-state solver and partial steady state.
// References: dense Bartels-Stewart (an independent code path), closed forms, seed Example 4.8
// (with docs/references.md#corrections) and brute-force propagation of the covariance recursion.
#include "covprop/solvers/block_triangular.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>

#include <unsupported/Eigen/MatrixFunctions>

#include "covprop/solvers/lyapunov.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

constexpr EquationKind kC = EquationKind::kContinuous;
constexpr EquationKind kD = EquationKind::kDiscrete;

double RelDiff(const Matrix& a, const Matrix& b) {
  const double nb = b.norm();
  return nb > 0 ? (a - b).norm() / nb : (a - b).norm();
}

Matrix Dense(EquationKind kind, const Matrix& A, const Matrix& Q) {
  LyapunovOptions o;
  o.method = LyapunovMethod::kBartelsStewart;
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kind, A, Q, &P, o);
  EXPECT_EQ(s.status, Status::kSuccess) << s.message;
  return P;
}

// A random symmetric permutation applied to A and Q (state i of the result is state perm[i]
// of the input).
void Permute(unsigned seed, Matrix* A, Matrix* Q) {
  const Eigen::Index n = A->rows();
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::mt19937 rng(seed);
  std::shuffle(perm.begin(), perm.end(), rng);
  Matrix B(n, n), R(n, n);
  for (Eigen::Index c = 0; c < n; ++c)
    for (Eigen::Index r = 0; r < n; ++r) {
      B(r, c) = (*A)(perm[r], perm[c]);
      R(r, c) = (*Q)(perm[r], perm[c]);
    }
  *A = B;
  *Q = R;
}

// Random block upper triangular A with diagonal blocks of size 1-4 (2x2 blocks with complex
// eigenvalues included), sparse random coupling, Q with structurally zero blocks, then a
// random symmetric permutation. Stable (continuous: Re l <= -0.3; discrete: |l| <= 0.9).
void RandomBlockTriangular(EquationKind kind, int n_target, unsigned seed, Matrix* A,
                           Matrix* Q, int* num_blocks) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> size_dist(1, 4);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<int> start{0};
  while (start.back() < n_target) start.push_back(start.back() + size_dist(rng));
  const int n = start.back(), K = static_cast<int>(start.size()) - 1;
  *num_blocks = K;
  *A = Matrix::Zero(n, n);
  Matrix G = Matrix::Zero(n, n);
  for (int b = 0; b < K; ++b) {
    const int m = start[b + 1] - start[b];
    Matrix D;
    if (m == 2 && u(rng) < 0.7) {  // complex pair a +- i w (irreducible 2x2)
      const double a = -0.3 - u(rng), w = 0.5 + 2 * u(rng);
      D.resize(2, 2);
      D << a, w, -w * (0.5 + u(rng)), a;
    } else {
      D = kind == kC ? test::RandomStableContinuous(m, seed * 31 + b)
                     : test::RandomStableDiscrete(m, seed * 31 + b, 0.3 + 0.5 * u(rng));
      D += 1e-3 * Matrix::Ones(m, m);  // make sure the block is irreducible
    }
    if (kind == kD && m == 2 && D(0, 1) * D(1, 0) < 0) {  // scale the complex pair into |l|<0.9
      const double rho = D.eigenvalues().cwiseAbs().maxCoeff();
      D *= (0.3 + 0.55 * u(rng)) / rho;
    }
    A->block(start[b], start[b], m, m) = D;
    for (int c = b + 1; c < K; ++c)
      if (u(rng) < 0.3)
        A->block(start[b], start[c], m, start[c + 1] - start[c]) =
            (kind == kC ? 1.0 : 0.3) *
            test::RandomNormal(m, start[c + 1] - start[c], seed * 1000 + b * 37 + c);
    // Noise on about half of the blocks, some with full input matrices.
    if (u(rng) < 0.5) G.block(start[b], start[b], m, m) = test::RandomNormal(m, m, seed + 7 * b);
  }
  if (G.isZero()) G(n - 1, n - 1) = 1.0;
  Matrix QQ = G * G.transpose();
  *Q = 0.5 * (QQ + QQ.transpose());
  Permute(seed + 99, A, Q);
}

// INS-like model: a damped 9-state navigation block (position, velocity, attitude errors,
// Schuler-like couplings) driven by `imus` IMUs of `per_imu` first-order Gauss-Markov sensor
// errors; each sensor state drives one velocity or attitude state.
void InsLike(EquationKind kind, int imus, int per_imu, Matrix* A, Matrix* Q) {
  const int n = 9 + imus * per_imu;
  *A = Matrix::Zero(n, n);
  *Q = Matrix::Zero(n, n);
  Matrix Fn = Matrix::Zero(9, 9);
  for (int a = 0; a < 3; ++a) {
    Fn(a, a) = -0.01;
    Fn(a, 3 + a) = 1.0;           // position <- velocity
    Fn(3 + a, a) = -1.5e-3;       // Schuler-like restoring term
    Fn(3 + a, 3 + a) = -0.02;
    Fn(3 + a, 6 + (a + 1) % 3) = 9.8;   // velocity <- attitude (specific force)
    Fn(6 + a, 3 + (a + 2) % 3) = -0.1;  // attitude <- velocity (transport rate)
    Fn(6 + a, 6 + a) = -0.05;
    Fn(6 + a, 6 + (a + 1) % 3) = 7.3e-5;  // earth rate: couples the three axes
    Fn(6 + (a + 1) % 3, 6 + a) = -7.3e-5;
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int s = 9; s < n; ++s) {
    const double tau = 10.0 * std::pow(100.0, u(rng));  // 10 .. 1000 s
    (*A)(s, s) = -1.0 / tau;
    (*Q)(s, s) = 2.0 * 1e-4 / tau;
    const int target = 3 + (s % 6);  // velocity (accelerometer) or attitude (gyro) state
    (*A)(target, s) = 0.1 * (0.5 + u(rng));
  }
  A->topLeftCorner(9, 9) = Fn;
  for (int a = 0; a < 9; ++a) (*Q)(a, a) = 1e-6;
  if (kind == kD) {  // A = exp(F dt) (keeps the block structure), Q dt
    const double dt = 0.5;
    *A = (dt * *A).exp();
    *Q *= dt;
  }
}

// ---- block structure -----------------------------------------------------------------------

TEST(BlockStructure, PermutationGivesBlockUpperTriangular) {
  for (unsigned seed : {1u, 2u, 3u}) {
    Matrix A, Q;
    int K;
    RandomBlockTriangular(kC, 30, seed, &A, &Q, &K);
    const BlockStructure s = AnalyzeBlockStructure(A);
    EXPECT_EQ(s.num_blocks(), K);
    EXPECT_EQ(s.block_start.front(), 0);
    EXPECT_EQ(s.block_start.back(), s.n);
    std::vector<int> sorted = s.permutation;
    std::sort(sorted.begin(), sorted.end());
    for (int i = 0; i < s.n; ++i) EXPECT_EQ(sorted[i], i);
    // Every nonzero A(r, c) has block(r) <= block(c): upper block triangular.
    for (int c = 0; c < s.n; ++c)
      for (int r = 0; r < s.n; ++r)
        if (A(r, c) != 0.0) EXPECT_LE(s.block_of_state[r], s.block_of_state[c]);
  }
}

TEST(BlockStructure, Errors) {
  EXPECT_THROW(AnalyzeBlockStructure(Matrix::Zero(2, 3)), std::invalid_argument);
  const BlockStructure s = AnalyzeBlockStructure(Matrix(0, 0));
  EXPECT_EQ(s.num_blocks(), 0);
}

// ---- full solve against dense Bartels-Stewart ----------------------------------------------

TEST(BlockTriangularSolve, RandomAgainstDense) {
  for (EquationKind kind : {kC, kD}) {
    for (unsigned seed = 1; seed <= 8; ++seed) {
      SCOPED_TRACE(std::string(ToString(kind)) + " seed " + std::to_string(seed));
      Matrix A, Q;
      int K;
      RandomBlockTriangular(kind, 12 + 9 * seed, seed, &A, &Q, &K);
      Matrix P;
      const LyapunovSummary s = SolveLyapunovBlockTriangular(kind, A, Q, &P);
      ASSERT_EQ(s.status, Status::kSuccess) << s.message;
      EXPECT_EQ(s.method, LyapunovMethod::kBlockTriangular);
      EXPECT_TRUE(s.stable);
      EXPECT_TRUE(s.is_covariance);
      EXPECT_LT(s.relative_residual, 1e-14);
      // The reported residual is the contract's (checked with the dense formula).
      EXPECT_NEAR(s.relative_residual, RelativeResidual(kind, A, Q, P), 1e-15);
      EXPECT_EQ(P, P.transpose());  // exactly symmetric
      EXPECT_LT(RelDiff(P, Dense(kind, A, Q)), 1e-11);
      EXPECT_GT(test::RelativeMinEigenvalue(P), -1e-12);
      EXPECT_EQ(s.eigenvalues.size(), A.rows());
    }
  }
}

TEST(BlockTriangularSolve, InsLikeAgainstDenseWithStructuralZeros) {
  for (EquationKind kind : {kC, kD}) {
    SCOPED_TRACE(ToString(kind));
    Matrix A, Q;
    InsLike(kind, 3, 12, &A, &Q);  // 45 states
    const BlockStructure st = AnalyzeBlockStructure(A);
    EXPECT_EQ(st.num_blocks(), 1 + 36);
    EXPECT_EQ(st.MaxBlockSize(), 9);
    Matrix P;
    const LyapunovSummary s = SolveLyapunovBlockTriangular(kind, A, Q, &P, {}, &st);
    ASSERT_EQ(s.status, Status::kSuccess) << s.message;
    EXPECT_LT(s.relative_residual, 1e-14);
    const Matrix Pd = Dense(kind, A, Q);
    EXPECT_LT(RelDiff(P, Pd), 1e-10);
    // Distinct sensor states are independent: their cross-covariance is exactly zero (never
    // formed), and the dense solution agrees to rounding.
    for (int a = 9; a < A.rows(); ++a)
      for (int b = 9; b < A.rows(); ++b)
        if (a != b) {
          EXPECT_EQ(P(a, b), 0.0);
          EXPECT_LT(std::abs(Pd(a, b)), 1e-12 * Pd.norm());
        }
    // Scalar Gauss-Markov variance in closed form.
    for (int a = 9; a < A.rows(); ++a) {
      const long double aa = A(a, a);  // long double: 1 - a^2 cancels for a near 1
      const double expect = static_cast<double>(
          kind == kC ? Q(a, a) / (-2.0L * aa) : Q(a, a) / (1.0L - aa * aa));
      EXPECT_NEAR(P(a, a), expect, 1e-14 * expect);
    }
  }
}

TEST(BlockTriangularSolve, ThreadCountDoesNotChangeTheResult) {
  for (EquationKind kind : {kC, kD}) {
    Matrix A, Q;
    InsLike(kind, 4, 20, &A, &Q);
    Matrix P1, P2, P0;
    BlockTriangularOptions o;
    o.num_threads = 1;
    SolveLyapunovBlockTriangular(kind, A, Q, &P1, o);
    o.num_threads = 2;
    SolveLyapunovBlockTriangular(kind, A, Q, &P2, o);
    o.num_threads = 0;
    SolveLyapunovBlockTriangular(kind, A, Q, &P0, o);
    EXPECT_EQ(P1, P2);  // bitwise
    EXPECT_EQ(P1, P0);
    Matrix B, R;
    int K;
    RandomBlockTriangular(kind, 60, 5, &B, &R, &K);
    o.num_threads = 1;
    SolveLyapunovBlockTriangular(kind, B, R, &P1, o);
    o.num_threads = 2;
    SolveLyapunovBlockTriangular(kind, B, R, &P2, o);
    EXPECT_EQ(P1, P2);
  }
}

TEST(BlockTriangularSolve, UnstableButUniqueSolvesTheEquation) {
  // Decoupled unstable block (eigenvalue 0.5) next to a stable one: unique algebraic solution,
  // not a covariance, with a warning (the dense solver's convention).
  Matrix F(3, 3);
  F << -1, 0.5, 0, 0, -2, 0, 0, 0, 0.5;
  const Matrix Q = Matrix::Identity(3, 3);
  Matrix P;
  const LyapunovSummary s = SolveLyapunovBlockTriangular(kC, F, Q, &P);
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_FALSE(s.stable);
  EXPECT_FALSE(s.is_covariance);
  EXPECT_FALSE(s.warnings.empty());
  EXPECT_NEAR(P(2, 2), -1.0, 1e-15);  // 2 * 0.5 p + 1 = 0
  EXPECT_LT(RelDiff(P, Dense(kC, F, Q)), 1e-14);
}

TEST(BlockTriangularSolve, NoUniqueSolutionAndBadInput) {
  // Continuous: eigenvalues 1 and -1 in decoupled blocks; the cross block is structurally
  // zero, but the solution is not unique (the dense solver's rule).
  Matrix F(2, 2);
  F << 1, 0, 0, -1;
  Matrix P;
  LyapunovSummary s = SolveLyapunovBlockTriangular(kC, F, Matrix::Identity(2, 2), &P);
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  EXPECT_FALSE(s.offending_eigenvalues.empty());
  EXPECT_FALSE(s.message.empty());
  // Discrete: 2 * 0.5 = 1.
  Matrix A(2, 2);
  A << 2, 1, 0, 0.5;
  s = SolveLyapunovBlockTriangular(kD, A, Matrix::Identity(2, 2), &P);
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  // Random walk: 0 + 0 = 0.
  s = SolveLyapunovBlockTriangular(kC, Matrix::Zero(1, 1), Matrix::Identity(1, 1), &P);
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  // Non-symmetric Q: not applicable.
  Matrix Qn(2, 2);
  Qn << 1, 0.5, 0, 1;
  s = SolveLyapunovBlockTriangular(kC, -Matrix::Identity(2, 2), Qn, &P);
  EXPECT_EQ(s.status, Status::kNotApplicable);
  // Programmer errors throw.
  EXPECT_THROW(SolveLyapunovBlockTriangular(kC, Matrix::Zero(2, 3), Qn, &P),
               std::invalid_argument);
  EXPECT_THROW(SolveLyapunovBlockTriangular(kC, -Matrix::Identity(3, 3), Qn, &P),
               std::invalid_argument);
  Matrix Fnan = -Matrix::Identity(2, 2);
  Fnan(0, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(SolveLyapunovBlockTriangular(kC, Fnan, Matrix::Identity(2, 2), &P),
               std::invalid_argument);
  BlockTriangularOptions bad;
  bad.num_threads = -1;
  EXPECT_THROW(SolveLyapunovBlockTriangular(kC, -Matrix::Identity(2, 2),
                                            Matrix::Identity(2, 2), &P, bad),
               std::invalid_argument);
  EXPECT_THROW(PartialSteadyState(kC, -Matrix::Identity(2, 2), Matrix::Identity(3, 3)),
               std::invalid_argument);
  EXPECT_EQ(PartialSteadyState(kC, -Matrix::Identity(2, 2), Qn).status,
            Status::kNotApplicable);
}

// ---- sparse full-solve paths -------------------------------------------------------------------

// Block upper triangular A with the given diagonal block sizes (complex pairs where a block
// has them), coupling with probability `coupling`, Q on the blocks listed in `noisy` (and,
// with cross_noise, a nonzero Q block between the first and last noisy blocks), then a random
// symmetric permutation.
void Structured(EquationKind kind, const std::vector<int>& sizes, double coupling,
                const std::vector<int>& noisy, bool cross_noise, unsigned seed, Matrix* A,
                Matrix* Q) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<int> start{0};
  for (int m : sizes) start.push_back(start.back() + m);
  const int n = start.back(), K = static_cast<int>(sizes.size());
  *A = Matrix::Zero(n, n);
  Matrix G = Matrix::Zero(n, n);
  for (int b = 0; b < K; ++b) {
    const int m = sizes[b];
    Matrix D = kind == kC ? test::RandomStableContinuous(m, seed * 17 + b)
                          : test::RandomStableDiscrete(m, seed * 17 + b, 0.4 + 0.4 * u(rng));
    D += 1e-3 * Matrix::Ones(m, m);  // irreducible
    if (kind == kD) D *= 0.85 / std::max(0.85, D.eigenvalues().cwiseAbs().maxCoeff());
    A->block(start[b], start[b], m, m) = D;
    for (int c = b + 1; c < K; ++c)
      if (u(rng) < coupling)
        A->block(start[b], start[c], m, sizes[c]) =
            (kind == kC ? 0.5 : 0.2) * test::RandomNormal(m, sizes[c], seed * 1000 + 31 * b + c);
  }
  for (int b : noisy)
    G.block(start[b], start[b], sizes[b], sizes[b]) = test::RandomNormal(sizes[b], sizes[b], b);
  Matrix QQ = G * G.transpose();
  if (cross_noise && noisy.size() >= 2) {
    const int a = noisy.front(), b = noisy.back();
    // Correlated noise of two blocks: [[G G^T, C], [C^T, G G^T]] stays PSD for a small C.
    const Matrix C = 0.1 * test::RandomNormal(sizes[a], sizes[b], seed + 5);
    QQ.block(start[a], start[b], sizes[a], sizes[b]) = C;
    QQ.block(start[b], start[a], sizes[b], sizes[a]) = C.transpose();
    QQ.block(start[a], start[a], sizes[a], sizes[a]) += Matrix::Identity(sizes[a], sizes[a]);
    QQ.block(start[b], start[b], sizes[b], sizes[b]) += Matrix::Identity(sizes[b], sizes[b]);
  }
  *Q = 0.5 * (QQ + QQ.transpose());
  Permute(seed + 3, A, Q);
}

void ExpectMatchesDense(EquationKind kind, const Matrix& A, const Matrix& Q, double tol) {
  Matrix P;
  const LyapunovSummary s = SolveLyapunovBlockTriangular(kind, A, Q, &P);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_EQ(P, P.transpose());
  EXPECT_LT(s.relative_residual, 1e-14);
  EXPECT_NEAR(s.relative_residual, RelativeResidual(kind, A, Q, P), 1e-15);
  EXPECT_LT(RelDiff(P, Dense(kind, A, Q)), tol);
}

TEST(BlockTriangularSparse, LargeBlocksAndScalarsAgainstDense) {
  // Blocks from 1 to 24 states: scalar pairs in closed form, column/row solves (one side
  // scalar), small and large (BLAS) products, the recursive kernels for big pairs.
  const std::vector<int> sizes{24, 1, 5, 1, 2, 17, 1, 1, 9, 3, 1, 20, 2, 1};
  for (EquationKind kind : {kC, kD})
    for (unsigned seed : {1u, 2u, 3u}) {
      SCOPED_TRACE(std::string(ToString(kind)) + " seed " + std::to_string(seed));
      Matrix A, Q;
      Structured(kind, sizes, 0.4, {1, 3, 5, 8, 11, 13}, true, seed, &A, &Q);
      ExpectMatchesDense(kind, A, Q, 1e-10);
    }
}

TEST(BlockTriangularSparse, ComplexPairBlocksAgainstDense) {
  // 2 x 2 blocks with complex eigenvalues (standardized Schur blocks) next to scalars.
  for (EquationKind kind : {kC, kD}) {
    const int K = 12;
    Matrix A = Matrix::Zero(2 * K, 2 * K), Q = Matrix::Zero(2 * K, 2 * K);
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int b = 0; b < K; ++b) {
      const double a = kind == kC ? -0.2 - u(rng) : 0.2 + 0.3 * u(rng), w = 0.3 + u(rng);
      Matrix D(2, 2);
      D << a, w, -w * (0.5 + u(rng)), a;
      if (kind == kD) D *= 0.9 / D.eigenvalues().cwiseAbs().maxCoeff();
      A.block(2 * b, 2 * b, 2, 2) = D;
      if (b + 1 < K) A.block(2 * b, 2 * b + 2, 2, 2) = test::RandomNormal(2, 2, b);
    }
    Q.bottomRightCorner(2, 2) = Matrix::Identity(2, 2);  // only the last block is driven
    Permute(11, &A, &Q);
    SCOPED_TRACE(ToString(kind));
    ExpectMatchesDense(kind, A, Q, 1e-11);
  }
}

TEST(BlockTriangularSparse, StructurallyZeroPairsAreExactlyZero) {
  // Two decoupled chains: blocks 0 <- 1 <- 2 (noise on 2) and 3 <- 4 (noise on 4). Pairs
  // across the chains have no forcing and must be exactly zero; so are the rows of block 5,
  // which is driven by nothing and has no noise. With cross noise between 2 and 4 the cross
  // pairs are forced and must match the dense solution instead.
  for (EquationKind kind : {kC, kD})
    for (bool cross : {false, true}) {
      SCOPED_TRACE(std::string(ToString(kind)) + (cross ? " cross noise" : ""));
      const std::vector<int> sizes{3, 1, 2, 4, 1, 2};
      std::vector<int> start{0};
      for (int m : sizes) start.push_back(start.back() + m);
      const int n = start.back();
      Matrix A = Matrix::Zero(n, n);
      for (int b = 0; b < 6; ++b)
        A.block(start[b], start[b], sizes[b], sizes[b]) =
            kind == kC ? test::RandomStableContinuous(sizes[b], 40 + b)
                       : test::RandomStableDiscrete(sizes[b], 40 + b, 0.7);
      A.block(start[0], start[1], 3, 1) = test::RandomNormal(3, 1, 1);
      A.block(start[1], start[2], 1, 2) = test::RandomNormal(1, 2, 2);
      A.block(start[3], start[4], 4, 1) = test::RandomNormal(4, 1, 3);
      Matrix Q = Matrix::Zero(n, n);
      Q.block(start[2], start[2], 2, 2) = Matrix::Identity(2, 2);
      Q(start[4], start[4]) = 2.0;
      if (cross) {
        Q.block(start[2], start[4], 2, 1) << 0.3, -0.2;
        Q.block(start[4], start[2], 1, 2) << 0.3, -0.2;
      }
      Matrix P;
      const LyapunovSummary s = SolveLyapunovBlockTriangular(kind, A, Q, &P);
      ASSERT_EQ(s.status, Status::kSuccess) << s.message;
      EXPECT_NEAR(s.relative_residual, RelativeResidual(kind, A, Q, P), 1e-15);
      const Matrix Pd = Dense(kind, A, Q);
      EXPECT_LT(RelDiff(P, Pd), 1e-12);
      auto chain = [&](int r) { return r < start[3] ? 0 : r < start[5] ? 1 : 2; };
      for (int c = 0; c < n; ++c)
        for (int r = 0; r < n; ++r) {
          const bool zero = chain(r) == 2 || chain(c) == 2 || (!cross && chain(r) != chain(c));
          if (zero) EXPECT_EQ(P(r, c), 0.0) << r << ", " << c;
          else EXPECT_NE(P(r, c), 0.0) << r << ", " << c;
        }
    }
}

TEST(BlockTriangularSparse, InputChecksOnTheNonzeros) {
  const Matrix F = -Matrix::Identity(3, 3);
  Matrix P;
  // Symmetry: a nonzero whose mirror is an exact zero, and -0.0 mirrored by +0.0 (equal).
  Matrix Q = Matrix::Identity(3, 3);
  Q(0, 2) = 1e-3;
  EXPECT_EQ(SolveLyapunovBlockTriangular(kC, F, Q, &P).status, Status::kNotApplicable);
  Q(0, 2) = -0.0;
  LyapunovSummary s = SolveLyapunovBlockTriangular(kC, F, Q, &P);
  EXPECT_EQ(s.status, Status::kSuccess);
  EXPECT_TRUE(s.symmetric_q);
  EXPECT_EQ(P, 0.5 * Matrix::Identity(3, 3));
  // Non-finite entries are named (1-based), first in column order, as RequireFinite does.
  Q = Matrix::Identity(3, 3);
  Q(2, 1) = Q(1, 2) = std::numeric_limits<double>::infinity();
  try {
    SolveLyapunovBlockTriangular(kC, F, Q, &P);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("Q has a non-finite entry at (3, 2)"),
              std::string::npos)
        << e.what();
  }
  Matrix Fn = F;
  Fn(1, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(SolveLyapunovBlockTriangular(kC, Fn, Matrix::Identity(3, 3), &P),
               std::invalid_argument);
  // A structure that does not belong to A (A is lower triangular in it): an error, no crash.
  Matrix L = -Matrix::Identity(3, 3);
  L(0, 1) = 0.5;  // 0 <- 1
  BlockStructure wrong = AnalyzeBlockStructure(L.transpose());
  EXPECT_THROW(SolveLyapunovBlockTriangular(kC, L, Matrix::Identity(3, 3), &P, {}, &wrong),
               std::invalid_argument);
  BlockStructure small = AnalyzeBlockStructure(-Matrix::Identity(2, 2));
  EXPECT_THROW(SolveLyapunovBlockTriangular(kC, L, Matrix::Identity(3, 3), &P, {}, &small),
               std::invalid_argument);
  // An indefinite Q: solved, but not a covariance (PSD test by components of Q's graph).
  Matrix Qi = Matrix::Identity(3, 3);
  Qi(0, 1) = Qi(1, 0) = 2.0;  // the {0, 1} component is indefinite
  s = SolveLyapunovBlockTriangular(kC, F, Qi, &P);
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_FALSE(s.is_covariance);
  EXPECT_FALSE(s.warnings.empty());
  EXPECT_FALSE(IsPositiveSemidefiniteByComponents(Qi));
  Qi(0, 1) = Qi(1, 0) = 0.5;
  EXPECT_TRUE(IsPositiveSemidefiniteByComponents(Qi));
  EXPECT_FALSE(IsPositiveSemidefiniteByComponents(-Matrix::Identity(2, 2)));
}

TEST(BlockTriangularSparse, EmptyAndScalarProblems) {
  Matrix P;
  LyapunovSummary s = SolveLyapunovBlockTriangular(kC, Matrix(0, 0), Matrix(0, 0), &P);
  EXPECT_EQ(s.status, Status::kSuccess);
  EXPECT_EQ(P.size(), 0);
  // Scalars in closed form: p = q / (-2a) and p = q / (1 - a^2).
  s = SolveLyapunovBlockTriangular(kC, Matrix::Constant(1, 1, -0.5), Matrix::Constant(1, 1, 3),
                                   &P);
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_DOUBLE_EQ(P(0, 0), 3.0);
  s = SolveLyapunovBlockTriangular(kD, Matrix::Constant(1, 1, 0.5), Matrix::Constant(1, 1, 3),
                                   &P);
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_DOUBLE_EQ(P(0, 0), 4.0);
  // Zero noise: P = 0 exactly, residual 0.
  s = SolveLyapunovBlockTriangular(kD, 0.5 * Matrix::Identity(4, 4), Matrix::Zero(4, 4), &P);
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_TRUE(P.isZero(0.0));
  EXPECT_EQ(s.relative_residual, 0.0);
}

// ---- through LyapunovSolver ------------------------------------------------------------------

// auto's shortcut: a state whose row and column are full makes A's graph strongly connected
// (one block), so auto goes dense without the block analysis. The same block-triangular A
// without that row is solved by blocks; with it, densely; both solutions are right.
TEST(BlockTriangularSolve, AutoGoesDenseForAStronglyConnectedA) {
  for (EquationKind kind : {kC, kD}) {
    const int nb = 6, b = 8, n = nb * b;
    Matrix A = Matrix::Zero(n, n);
    for (int k = 0; k < nb; ++k) {
      A.block(k * b, k * b, b, b) = kind == kC ? test::RandomStableContinuous(b, 200 + k)
                                               : test::RandomStableDiscrete(b, 200 + k, 0.7);
      for (int l = 0; l < k; ++l)
        A.block(k * b, l * b, b, b) = 0.05 * test::RandomNormal(b, b, 300 + 10 * k + l);
    }
    const Matrix Q = test::RandomPsd(n, n, 400);
    LyapunovOptions o;  // auto
    Matrix P;
    LyapunovSummary s = SolveLyapunov(kind, A, Q, &P, o);
    ASSERT_EQ(s.status, Status::kSuccess) << s.message;
    EXPECT_EQ(s.method, LyapunovMethod::kBlockTriangular);
    EXPECT_LT(RelDiff(P, Dense(kind, A, Q)), 1e-10);
    // Row 0 full as well (column 0 already is): one strongly connected block.
    Matrix B = A;
    for (int j = 1; j < n; ++j) B(0, j) = 0.01 * std::cos(1.0 + j);
    ASSERT_TRUE((B.col(0).array() != 0.0).all());
    s = SolveLyapunov(kind, B, Q, &P, o);
    ASSERT_EQ(s.status, Status::kSuccess) << s.message;
    EXPECT_EQ(s.method, LyapunovMethod::kBartelsStewart);
    EXPECT_LT(s.relative_residual, 1e-14);
    EXPECT_LT(RelDiff(P, Dense(kind, B, Q)), 1e-10);
  }
}

TEST(BlockTriangularSolve, LyapunovSolverMethodAndAuto) {
  LyapunovMethod m;
  ASSERT_TRUE(FromString("block-triangular", &m));
  EXPECT_EQ(m, LyapunovMethod::kBlockTriangular);
  for (EquationKind kind : {kC, kD}) {
    Matrix A, Q;
    InsLike(kind, 2, 15, &A, &Q);  // 39 states
    const Matrix Pd = Dense(kind, A, Q);
    for (LyapunovMethod method : {LyapunovMethod::kBlockTriangular, LyapunovMethod::kAuto}) {
      LyapunovOptions o;
      o.method = method;
      Matrix P;
      const LyapunovSummary s = SolveLyapunov(kind, A, Q, &P, o);
      ASSERT_EQ(s.status, Status::kSuccess) << s.message;
      EXPECT_EQ(s.method, LyapunovMethod::kBlockTriangular);  // auto: the structure pays
      EXPECT_LT(s.relative_residual, 1e-14);
      EXPECT_LT(RelDiff(P, Pd), 1e-10);
      EXPECT_NE(s.BriefReport().find("block-triangular"), std::string::npos);
    }
    // A non-symmetric Q: auto falls back to dense, the explicit method refuses.
    Matrix Qn = Q;
    Qn(0, 1) += 1e-7;
    LyapunovOptions o;
    Matrix P;
    EXPECT_EQ(SolveLyapunov(kind, A, Qn, &P, o).method, LyapunovMethod::kBartelsStewart);
    o.method = LyapunovMethod::kBlockTriangular;
    EXPECT_EQ(SolveLyapunov(kind, A, Qn, &P, o).status, Status::kNotApplicable);
    // Generalized form: not applicable to the block method.
    const Matrix E = Matrix::Identity(A.rows(), A.rows());
    EXPECT_EQ(SolveLyapunov(kind, A, Q, &P, o, &E).status, Status::kNotApplicable);
  }
  // Dense irreducible A: auto stays dense.
  const Matrix F = test::RandomStableContinuous(40, 3);
  Matrix P;
  EXPECT_EQ(SolveLyapunov(kC, F, test::RandomPsd(40, 3, 4), &P).method,
            LyapunovMethod::kBartelsStewart);
}

// One analysis of A, several right-hand sides; the two-phase form gives the same bits; the
// LyapunovSolver (auto) that keeps one gives the same P for each Q as the one-shot function.
TEST(BlockTriangularSolverReuse, OneAnalysisManyRightHandSides) {
  for (EquationKind kind : {kC, kD}) {
    Matrix A, Q0;
    int K;
    RandomBlockTriangular(kind, 60, 21, &A, &Q0, &K);
    BlockTriangularSolver solver;
    const LyapunovSummary& a = solver.compute(kind, A);
    ASSERT_EQ(a.status, Status::kSuccess) << a.message;
    EXPECT_EQ(a.eigenvalues.size(), A.rows());
    BlockTriangularSolver two;
    double flops = -1.0;
    const BlockStructure& st = two.analyzePattern(A, &flops);
    EXPECT_EQ(st.num_blocks(), AnalyzeBlockStructure(A).num_blocks());
    EXPECT_DOUBLE_EQ(flops, EstimateBlockSolverFlops(st, A));
    ASSERT_EQ(two.factorize(kind).status, Status::kSuccess);
    LyapunovSolver reused(kind);  // auto: picks the block solver and keeps it
    reused.compute(A);
    for (unsigned k = 0; k < 3; ++k) {
      SCOPED_TRACE(std::string(ToString(kind)) + " rhs " + std::to_string(k));
      const Matrix Q = k == 0 ? Q0 : Matrix(test::RandomPsd(A.rows(), 2 + k, 30 + k));
      Matrix P, P2, P3, Pref;
      const LyapunovSummary s = solver.solve(Q, &P);
      ASSERT_EQ(s.status, Status::kSuccess) << s.message;
      EXPECT_TRUE(s.is_covariance);
      EXPECT_LT(s.relative_residual, 1e-14);
      ASSERT_EQ(SolveLyapunovBlockTriangular(kind, A, Q, &Pref).status, Status::kSuccess);
      EXPECT_EQ(P, Pref);
      ASSERT_EQ(two.solve(Q, &P2).status, Status::kSuccess);
      EXPECT_EQ(P2, Pref);
      ASSERT_EQ(reused.solve(Q, &P3), Status::kSuccess);
      EXPECT_EQ(reused.summary().method, LyapunovMethod::kBlockTriangular);
      EXPECT_EQ(P3, Pref);
      EXPECT_LT(RelDiff(P, Dense(kind, A, Q)), 1e-11);
    }
    // Non-symmetric Q: not applicable (the analysis stays usable).
    Matrix Qn = Q0, P;
    Qn(0, 1) += 1.0;
    EXPECT_EQ(solver.solve(Qn, &P).status, Status::kNotApplicable);
    EXPECT_EQ(solver.solve(Q0, &P).status, Status::kSuccess);
    // Wrong size and non-finite Q throw.
    EXPECT_THROW(solver.solve(Matrix::Zero(3, 3), &P), std::invalid_argument);
    Matrix Qbad = Q0;
    Qbad(2, 2) = std::numeric_limits<double>::infinity();
    EXPECT_THROW(solver.solve(Qbad, &P), std::invalid_argument);
  }
}

TEST(BlockTriangularSolverReuse, ErrorsAndFailedAnalysis) {
  BlockTriangularSolver solver;
  Matrix P;
  EXPECT_THROW(solver.solve(Matrix::Zero(2, 2), &P), std::logic_error);
  EXPECT_THROW(solver.factorize(kC), std::logic_error);
  EXPECT_THROW(solver.compute(kC, Matrix::Zero(2, 3)), std::invalid_argument);
  Matrix A = Matrix::Identity(3, 3);
  A(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(solver.compute(kC, A), std::invalid_argument);
  // l_1 + l_2 = 0: no unique solution, reported by compute() and by every solve().
  Matrix F = Matrix::Zero(3, 3);
  F(0, 0) = 1.0;
  F(1, 1) = -1.0;
  F(2, 2) = -2.0;
  EXPECT_EQ(solver.compute(kC, F).status, Status::kNoUniqueSolution);
  EXPECT_FALSE(solver.analysis().offending_eigenvalues.empty());
  EXPECT_EQ(solver.solve(Matrix::Identity(3, 3), &P).status, Status::kNoUniqueSolution);
  // A structure of another size is refused.
  const BlockStructure other = AnalyzeBlockStructure(Matrix::Identity(4, 4));
  EXPECT_THROW(solver.compute(kC, F, {}, &other), std::invalid_argument);
}

// ---- partial steady state --------------------------------------------------------------------

TEST(PartialSteadyState, SeedExample4_8) {
  // x1_k = -x1_{k-1} + x2_{k-1}; x2_k = e^-1 x2_{k-1} + sqrt(1 - e^-2) w
  // (docs/references.md#corrections).
  const double e1 = std::exp(-1.0);
  Matrix A(2, 2);
  A << -1, 1, 0, e1;
  Matrix Q = Matrix::Zero(2, 2);
  Q(1, 1) = 1.0 - e1 * e1;
  const PartialSteadyStateSummary r = PartialSteadyState(kD, A, Q);
  ASSERT_EQ(r.status, Status::kSuccess) << r.message;
  EXPECT_EQ(r.steady_states, std::vector<int>{1});
  EXPECT_EQ(r.unsteady_states, std::vector<int>{0});
  EXPECT_FALSE(r.complete());
  ASSERT_EQ(r.P_steady.rows(), 1);
  EXPECT_NEAR(r.P_steady(0, 0), 1.0, 1e-15);
  EXPECT_NEAR(r.P(1, 1), 1.0, 1e-15);
  const double p12 = e1 / (1.0 + e1);  // 0.26894...
  EXPECT_NEAR(r.P(0, 1), p12, 1e-15);
  EXPECT_NEAR(r.P(1, 0), p12, 1e-15);
  EXPECT_NEAR(p12, 0.26894, 1e-5);
  EXPECT_TRUE(r.determined(0, 1));
  EXPECT_TRUE(r.determined(1, 1));
  EXPECT_FALSE(r.determined(0, 0));
  EXPECT_TRUE(std::isnan(r.P(0, 0)));
  EXPECT_LT(r.relative_residual, 1e-15);
  // Brute force: P_k = A P_{k-1} A^T + Q from P_0 = 0 (the seed's recursion). P12 and P22
  // settle at the values above, P11 grows without bound.
  Matrix Pk = Matrix::Zero(2, 2);
  for (int k = 0; k < 200; ++k) Pk = A * Pk * A.transpose() + Q;
  EXPECT_NEAR(Pk(1, 1), 1.0, 1e-12);
  EXPECT_NEAR(Pk(0, 1), p12, 1e-12);
  EXPECT_GT(Pk(0, 0), 50.0);
}

TEST(PartialSteadyState, IntegratedGaussMarkovContinuous) {
  // x1' = x2 (random walk driven by), x2' = -b x2 + w: P22 = q/(2b), P12 = q/(2b^2), P11 none.
  const double b = 0.7, q = 0.3;
  Matrix F(2, 2);
  F << 0, 1, 0, -b;
  Matrix Q = Matrix::Zero(2, 2);
  Q(1, 1) = q;
  const PartialSteadyStateSummary r = PartialSteadyState(kC, F, Q);
  ASSERT_EQ(r.status, Status::kSuccess);
  EXPECT_EQ(r.steady_states, std::vector<int>{1});
  EXPECT_EQ(r.unsteady_states, std::vector<int>{0});
  EXPECT_NEAR(r.P(1, 1), q / (2 * b), 1e-15);
  EXPECT_NEAR(r.P(0, 1), q / (2 * b * b), 1e-15);
  EXPECT_FALSE(r.determined(0, 0));
}

TEST(PartialSteadyState, StableDrivenByRandomWalkHasNone) {
  // x1' = -x1 + x2, x2' = w (random walk): neither variance settles.
  Matrix F(2, 2);
  F << -1, 1, 0, 0;
  const PartialSteadyStateSummary r = PartialSteadyState(kC, F, Matrix::Identity(2, 2));
  ASSERT_EQ(r.status, Status::kSuccess);
  EXPECT_TRUE(r.steady_states.empty());
  EXPECT_EQ(r.unsteady_states, (std::vector<int>{0, 1}));
  EXPECT_EQ(r.P_steady.size(), 0);
  EXPECT_FALSE(r.determined.any());
}

TEST(PartialSteadyState, DecoupledUnstableBlocksAgainstDenseSubproblem) {
  for (EquationKind kind : {kC, kD}) {
    SCOPED_TRACE(ToString(kind));
    // A stable INS-like part (45 states) plus, decoupled, a random walk / unit-circle state,
    // an unstable 2x2 block and a slowly stable state, shuffled.
    Matrix As, Qs;
    InsLike(kind, 3, 12, &As, &Qs);
    const int ns = static_cast<int>(As.rows()), n = ns + 4;
    Matrix A = Matrix::Zero(n, n), Q = Matrix::Zero(n, n);
    A.topLeftCorner(ns, ns) = As;
    Q.topLeftCorner(ns, ns) = Qs;
    if (kind == kC) {
      A(ns, ns) = 0.0;  // random walk
      A.block(ns + 1, ns + 1, 2, 2) << 0.2, 1.0, -1.0, 0.2;  // unstable oscillator
    } else {
      A(ns, ns) = 1.0;
      A.block(ns + 1, ns + 1, 2, 2) << 0.9, 0.6, -0.6, 0.9;  // |l| > 1
    }
    A(ns + 3, ns + 3) = kind == kC ? -0.5 : 0.5;  // stable, decoupled
    Q.bottomRightCorner(4, 4) = Matrix::Identity(4, 4);
    Matrix Ap = A, Qp = Q;
    // Shuffle and remember where the states went.
    std::vector<int> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    std::mt19937 rng(11);
    std::shuffle(perm.begin(), perm.end(), rng);
    for (int c = 0; c < n; ++c)
      for (int r = 0; r < n; ++r) Ap(r, c) = A(perm[r], perm[c]), Qp(r, c) = Q(perm[r], perm[c]);
    const PartialSteadyStateSummary res = PartialSteadyState(kind, Ap, Qp);
    ASSERT_EQ(res.status, Status::kSuccess) << res.message;
    std::vector<int> expect_unsteady;
    for (int k = 0; k < n; ++k)
      if (perm[k] >= ns && perm[k] <= ns + 2) expect_unsteady.push_back(k);
    EXPECT_EQ(res.unsteady_states, expect_unsteady);
    EXPECT_EQ(static_cast<int>(res.steady_states.size()), ns + 1);
    // The steady part equals the dense solution of the stable subproblem.
    Matrix Astab(ns + 1, ns + 1), Qstab(ns + 1, ns + 1);
    const auto& S = res.steady_states;
    for (int c = 0; c <= ns; ++c)
      for (int r = 0; r <= ns; ++r) Astab(r, c) = Ap(S[r], S[c]), Qstab(r, c) = Qp(S[r], S[c]);
    EXPECT_LT(RelDiff(res.P_steady, Dense(kind, Astab, Qstab)), 1e-10);
    EXPECT_LT(res.relative_residual, 1e-14);
    // Cross blocks with the unstable states: zero forcing, so determined (= 0) exactly when
    // the pair operator is stable. Continuous: -0.5 + 0.2 < 0 yes, -0.5 + 0 < 0 yes;
    // discrete: 0.5 * 1.08 < 1 yes, 0.5 * 1 < 1 yes. Random walk with itself: no.
    for (int a : res.unsteady_states) {
      EXPECT_FALSE(res.determined(a, a));
      EXPECT_TRUE(std::isnan(res.P(a, a)));
    }
    int slow = -1;
    for (int k = 0; k < n; ++k)
      if (perm[k] == ns + 3) slow = k;
    for (int a : res.unsteady_states) {
      EXPECT_TRUE(res.determined(slow, a));
      EXPECT_EQ(res.P(slow, a), 0.0);
    }
    // A stable state with a fast eigenvalue next to the unstable oscillator: the pair
    // -1/tau + 0.2 can be > 0 for slow sensors (tau > 5 s), so those cross blocks stay
    // undetermined while the sensors themselves are steady.
    if (kind == kC) {
      int undetermined_cross = 0;
      for (int a : res.steady_states)
        for (int b : res.unsteady_states)
          if (!res.determined(a, b)) ++undetermined_cross;
      EXPECT_GT(undetermined_cross, 0);
    }
  }
}

TEST(PartialSteadyState, StableModelIsComplete) {
  Matrix A, Q;
  int K;
  RandomBlockTriangular(kD, 40, 9, &A, &Q, &K);
  const PartialSteadyStateSummary r = PartialSteadyState(kD, A, Q);
  ASSERT_EQ(r.status, Status::kSuccess);
  EXPECT_TRUE(r.complete());
  EXPECT_TRUE(r.determined.all());
  EXPECT_LT(RelDiff(r.P, Dense(kD, A, Q)), 1e-11);
  EXPECT_EQ(r.P_steady, r.P);
}

}  // namespace
}  // namespace covprop
