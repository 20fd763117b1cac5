// The PSD test by connected components (solvers/internal/psd_components.hpp) directly: the
// union-find of states, positive (semi)definite and indefinite components detected one by one,
// block-diagonal and permuted (interleaved) patterns, the shift delta, and the Cholesky factor
// of Q it leaves in the workspace when Q is one component.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include "covprop/solvers/internal/psd_components.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using internal::ShiftedCholeskyByComponents;
using internal::DisjointSets;

// The connected components of Q's graph (upper triangle), as the solvers build them.
DisjointSets SetsOf(const Matrix& Q) {
  const int n = static_cast<int>(Q.rows());
  DisjointSets sets(n);
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < c; ++r)
      if (Q(r, c) != 0.0) sets.Unite(r, c);
  return sets;
}

// The library's test on Q's own components (what LyapunovSolver and the block solver do).
bool PsdByComponents(const Matrix& Q, double delta, Matrix* work = nullptr,
                     bool* is_factor = nullptr) {
  DisjointSets sets = SetsOf(Q);
  Matrix local;
  return ShiftedCholeskyByComponents(Q, &sets, delta, work ? work : &local, is_factor);
}

// Symmetric matrix with the given eigenvalues (random orthogonal basis).
Matrix WithEigenvalues(const Vector& lambda, unsigned seed) {
  const Eigen::Index k = lambda.size();
  Eigen::HouseholderQR<Matrix> qr(test::RandomNormal(k, k, seed));
  const Matrix V = qr.householderQ() * Matrix::Identity(k, k);
  const Matrix S = V * lambda.asDiagonal() * V.transpose();
  return 0.5 * (S + S.transpose());
}

// Block diagonal matrix of the given blocks.
Matrix BlockDiagonal(const std::vector<Matrix>& blocks) {
  Eigen::Index n = 0;
  for (const Matrix& b : blocks) n += b.rows();
  Matrix Q = Matrix::Zero(n, n);
  Eigen::Index at = 0;
  for (const Matrix& b : blocks) {
    Q.block(at, at, b.rows(), b.cols()) = b;
    at += b.rows();
  }
  return Q;
}

// P Q P^T for the permutation taking state i to perm[i].
Matrix Permuted(const Matrix& Q, const std::vector<int>& perm) {
  const Eigen::Index n = Q.rows();
  Matrix R(n, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i) R(perm[i], perm[j]) = Q(i, j);
  return R;
}

// Reference answer: Q_g + delta I positive definite for every component g (eigenvalues).
bool ReferencePsd(const Matrix& Q, double delta) {
  const int n = static_cast<int>(Q.rows());
  DisjointSets sets = SetsOf(Q);
  for (int root = 0; root < n; ++root) {
    std::vector<int> members;
    for (int i = 0; i < n; ++i)
      if (sets.Find(i) == root) members.push_back(i);
    if (members.empty()) continue;
    const Eigen::Index k = static_cast<Eigen::Index>(members.size());
    Matrix S(k, k);
    for (Eigen::Index a = 0; a < k; ++a)
      for (Eigen::Index b = 0; b < k; ++b) S(a, b) = Q(members[a], members[b]);
    Eigen::SelfAdjointEigenSolver<Matrix> es(S, Eigen::EigenvaluesOnly);
    if (!(es.eigenvalues().minCoeff() + delta > 0.0)) return false;
  }
  return true;
}

TEST(PsdComponents, StateSetsRootIsTheSmallestMember) {
  DisjointSets sets(8);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(sets.Find(i), i);
  sets.Unite(5, 7);
  sets.Unite(7, 2);
  sets.Unite(3, 4);
  EXPECT_EQ(sets.Find(7), 2);
  EXPECT_EQ(sets.Find(5), 2);
  EXPECT_EQ(sets.Find(2), 2);
  EXPECT_EQ(sets.Find(4), 3);
  EXPECT_EQ(sets.Find(0), 0);
  sets.Unite(4, 5);  // joins {2, 5, 7} and {3, 4}
  for (int i : {2, 3, 4, 5, 7}) EXPECT_EQ(sets.Find(i), 2) << i;
  sets.Unite(5, 3);  // already one set: no change
  EXPECT_EQ(sets.Find(3), 2);
  EXPECT_EQ(sets.Find(6), 6);
  EXPECT_EQ(sets.Find(1), 1);
}

TEST(PsdComponents, EachComponentIsJudgedOnItsOwn) {
  const Matrix good3 = WithEigenvalues((Vector(3) << 1.0, 2.0, 0.5).finished(), 1);
  const Matrix good2 = WithEigenvalues((Vector(2) << 3.0, 0.25).finished(), 2);
  const Matrix bad3 = WithEigenvalues((Vector(3) << 1.0, -0.1, 2.0).finished(), 3);
  const Matrix one = Matrix::Constant(1, 1, 4.0);
  const Matrix negative_one = Matrix::Constant(1, 1, -1e-3);
  const double delta = 1e-12;
  EXPECT_TRUE(PsdByComponents(BlockDiagonal({good3, one, good2}), delta));
  // One indefinite block, anywhere, makes the answer false.
  EXPECT_FALSE(PsdByComponents(BlockDiagonal({bad3, one, good2}), delta));
  EXPECT_FALSE(PsdByComponents(BlockDiagonal({good3, one, good2, bad3}), delta));
  // An indefinite single state (handled by the scalar test, not a Cholesky).
  EXPECT_FALSE(PsdByComponents(BlockDiagonal({good3, negative_one, good2}), delta));
  // The reference (the eigenvalues of each component) agrees on every case.
  for (const auto& blocks : {std::vector<Matrix>{good3, one, good2},
                             std::vector<Matrix>{bad3, one, good2},
                             std::vector<Matrix>{good3, negative_one, good2}}) {
    const Matrix Q = BlockDiagonal(blocks);
    EXPECT_EQ(PsdByComponents(Q, delta), ReferencePsd(Q, delta));
  }
}

TEST(PsdComponents, PermutedPatternsGiveTheSameAnswer) {
  // Components interleaved by a random permutation: the test must follow the graph, not the
  // index ranges.
  std::mt19937 rng(17);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Matrix> blocks;
    int n = 0;
    const bool make_bad = trial % 2 == 1;
    for (int b = 0; b < 5; ++b) {
      const int k = 1 + static_cast<int>(rng() % 4);
      Vector lambda = Vector::LinSpaced(k, 0.5, 2.0);
      if (make_bad && b == trial % 5) lambda(0) = -0.05;
      blocks.push_back(k == 1 ? Matrix(lambda.asDiagonal())
                              : WithEigenvalues(lambda, 31 * trial + b));
      n += k;
    }
    std::vector<int> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), rng);
    const Matrix Q = Permuted(BlockDiagonal(blocks), perm);
    EXPECT_EQ(PsdByComponents(Q, 1e-12), !make_bad) << "trial " << trial;
    EXPECT_EQ(PsdByComponents(Q, 1e-12), ReferencePsd(Q, 1e-12)) << "trial " << trial;
  }
}

TEST(PsdComponents, TheShiftDecidesTheBorderline) {
  // Q + delta I with an eigenvalue -1e-6: definite for delta 1e-4, not for 1e-8.
  const Matrix Q = WithEigenvalues((Vector(4) << -1e-6, 1.0, 2.0, 3.0).finished(), 5);
  EXPECT_TRUE(PsdByComponents(Q, 1e-4));
  EXPECT_FALSE(PsdByComponents(Q, 1e-8));
  // A singular PSD Q (rank 1, the usual G Q G^T) passes with a rounding-level shift.
  const Vector v = (Vector(5) << 1.0, -2.0, 0.5, 3.0, 1.0).finished();
  const Matrix rank1 = v * v.transpose();
  const double delta =
      64.0 * 5 * std::numeric_limits<double>::epsilon() * rank1.cwiseAbs().colwise().sum().maxCoeff();
  EXPECT_TRUE(PsdByComponents(rank1, delta));
  // A zero diagonal state alone: positive only with a positive shift (strict test).
  const Matrix zero_state = BlockDiagonal({Matrix::Constant(1, 1, 0.0), Matrix::Identity(2, 2)});
  EXPECT_TRUE(PsdByComponents(zero_state, 1e-300));
  EXPECT_FALSE(PsdByComponents(zero_state, 0.0));
}

TEST(PsdComponents, OneComponentLeavesTheCholeskyFactorOfQ) {
  const Matrix Q = test::RandomPsd(7, 7, 21);  // dense: one component
  const double delta = 1e-10;
  Matrix work;
  bool is_factor = false;
  ASSERT_TRUE(PsdByComponents(Q, delta, &work, &is_factor));
  ASSERT_TRUE(is_factor);
  ASSERT_EQ(work.rows(), 7);
  ASSERT_EQ(work.cols(), 7);
  const Matrix R = work.triangularView<Eigen::Upper>();
  const Matrix shifted = Q + delta * Matrix::Identity(7, 7);
  EXPECT_LE((R.transpose() * R - shifted).norm(), 1e-14 * shifted.norm());
  EXPECT_TRUE((R.diagonal().array() > 0.0).all());
  // Below the diagonal the workspace still holds Q's own entries.
  for (Eigen::Index j = 0; j < 7; ++j)
    for (Eigen::Index i = j + 1; i < 7; ++i) EXPECT_EQ(work(i, j), Q(i, j)) << i << ", " << j;
}

TEST(PsdComponents, NoFactorFromSeveralComponentsOrAFailure) {
  Matrix work;
  bool is_factor = true;
  const Matrix blocks = BlockDiagonal({test::RandomPsd(3, 3, 1), test::RandomPsd(2, 2, 2)});
  EXPECT_TRUE(PsdByComponents(blocks, 1e-12, &work, &is_factor));
  EXPECT_FALSE(is_factor);  // several components: work holds no factor of Q
  is_factor = true;
  const Matrix indefinite = WithEigenvalues((Vector(4) << 1.0, -1.0, 2.0, 3.0).finished(), 9);
  EXPECT_FALSE(PsdByComponents(indefinite, 1e-12, &work, &is_factor));
  EXPECT_FALSE(is_factor);
  // The flag is optional.
  DisjointSets sets = SetsOf(indefinite);
  EXPECT_FALSE(ShiftedCholeskyByComponents(indefinite, &sets, 1e-12, &work));
}

TEST(PsdComponents, EmptyMatrixIsPsd) {
  DisjointSets sets(0);
  Matrix work;
  bool is_factor = true;
  EXPECT_TRUE(ShiftedCholeskyByComponents(Matrix(0, 0), &sets, 0.0, &work, &is_factor));
  EXPECT_FALSE(is_factor);
}

}  // namespace
}  // namespace covprop
