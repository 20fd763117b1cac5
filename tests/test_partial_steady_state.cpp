// Partial steady state against its rule and against brute-force propagation; one block kernel
// for the partial and the full solve. References: the rule of
// docs/block-triangular.md#partial-steady-state evaluated directly on the blocks, the
// covariance recursion P_k = A P_{k-1} A^T + Q, the full block solve (bitwise).
#include "covprop/solvers/block_triangular.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "test_support.hpp"

namespace covprop {
namespace {

constexpr EquationKind kC = EquationKind::kContinuous;
constexpr EquationKind kD = EquationKind::kDiscrete;

// Block upper triangular A (blocks of 1-3 states) with clearly stable and (a fraction
// `unstable_fraction`) clearly unstable diagonal blocks (discrete |l| <= 0.5 or about 1.3;
// continuous max Re l = -0.5 or +0.6), sparse coupling, noise on about half of the blocks,
// then a random symmetric permutation.
void MixedStability(EquationKind kind, int n_target, unsigned seed, double unstable_fraction,
                    Matrix* A, Matrix* Q) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> size_dist(1, 3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<int> start{0};
  while (start.back() < n_target) start.push_back(start.back() + size_dist(rng));
  const int n = start.back(), K = static_cast<int>(start.size()) - 1;
  *A = Matrix::Zero(n, n);
  Matrix G = Matrix::Zero(n, n);
  for (int b = 0; b < K; ++b) {
    const int m = start[b + 1] - start[b];
    const bool unstable = u(rng) < unstable_fraction;
    Matrix D = kind == kC ? test::RandomStableContinuous(m, seed * 53 + b)
                          : test::RandomStableDiscrete(m, seed * 53 + b, unstable ? 1.3 : 0.5);
    D += 1e-3 * Matrix::Ones(m, m);  // irreducible
    if (kind == kC && unstable) D.diagonal().array() += 1.1;
    A->block(start[b], start[b], m, m) = D;
    for (int c = b + 1; c < K; ++c)
      if (u(rng) < 0.3)
        A->block(start[b], start[c], m, start[c + 1] - start[c]) =
            0.3 * test::RandomNormal(m, start[c + 1] - start[c], seed * 1000 + b * 37 + c);
    if (u(rng) < 0.5) G.block(start[b], start[b], m, m) = test::RandomNormal(m, m, seed + 7 * b);
  }
  const Matrix QQ = G * G.transpose();
  const Matrix Qs = 0.5 * (QQ + QQ.transpose());
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  const Matrix As = *A;
  Q->resize(n, n);
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < n; ++r) {
      (*A)(r, c) = As(perm[r], perm[c]);
      (*Q)(r, c) = Qs(perm[r], perm[c]);
    }
}

// The rule of the header, evaluated directly on the blocks of the reported structure: pair
// (i, j) is determined iff its operator is stable and every block in its forcing is.
std::vector<std::vector<char>> DeterminedByTheRule(EquationKind kind, const Matrix& A,
                                                   const PartialSteadyStateSummary& r) {
  const BlockStructure& s = r.structure;
  const int K = s.num_blocks(), n = s.n;
  const double tau = 64.0 * n * std::numeric_limits<double>::epsilon();
  std::vector<double> max_re(K), max_abs(K);
  for (int b = 0; b < K; ++b) {
    const auto e = r.eigenvalues.segment(s.block_start[b], s.BlockSize(b));
    max_re[b] = e.real().maxCoeff();
    max_abs[b] = e.cwiseAbs().maxCoeff();
  }
  // coupled[i][k]: A_ik != 0 (i != k).
  std::vector<std::vector<char>> coupled(K, std::vector<char>(K, 0));
  for (int c = 0; c < n; ++c)
    for (int q = 0; q < n; ++q)
      if (A(q, c) != 0.0 && s.block_of_state[q] != s.block_of_state[c])
        coupled[s.block_of_state[q]][s.block_of_state[c]] = 1;
  std::vector<std::vector<char>> det(K, std::vector<char>(K, 0));
  for (int j = K - 1; j >= 0; --j)
    for (int i = j; i >= 0; --i) {
      bool ok = kind == kC
                    ? max_re[i] + max_re[j] < -tau * std::max(max_abs[i], max_abs[j])
                    : max_abs[i] * max_abs[j] < 1.0 - tau * std::max(1.0, max_abs[i] * max_abs[j]);
      for (int k = i; k < K && ok; ++k)
        for (int l = j; l < K && ok; ++l) {
          if (k == i && l == j) continue;
          const bool enters = kind == kC ? (l == j && coupled[i][k]) || (k == i && coupled[j][l])
                                         : (k == i || coupled[i][k]) && (l == j || coupled[j][l]);
          if (enters) ok = det[k][l] != 0;  // (k, l) was decided before (i, j)
        }
      det[i][j] = det[j][i] = ok;
    }
  return det;
}

TEST(PartialSteadyState, RandomMixedStabilityFollowsTheRule) {
  for (EquationKind kind : {kC, kD})
    for (unsigned seed = 1; seed <= 12; ++seed) {
      SCOPED_TRACE(std::string(ToString(kind)) + " seed " + std::to_string(seed));
      Matrix A, Q;
      MixedStability(kind, 10 + 3 * static_cast<int>(seed), seed, 0.3, &A, &Q);
      const PartialSteadyStateSummary r = PartialSteadyState(kind, A, Q);
      ASSERT_EQ(r.status, Status::kSuccess) << r.message;
      const auto det = DeterminedByTheRule(kind, A, r);
      const int n = static_cast<int>(A.rows());
      const auto& b = r.structure.block_of_state;
      int determined = 0;
      for (int c = 0; c < n; ++c)
        for (int q = 0; q < n; ++q) {
          EXPECT_EQ(r.determined(q, c), det[b[q]][b[c]] != 0) << q << ", " << c;
          EXPECT_EQ(std::isnan(r.P(q, c)), !r.determined(q, c));
          determined += r.determined(q, c);
        }
      // The equation holds on the determined entries (their forcing involves only determined
      // entries): residual with the undetermined ones set to zero.
      const Matrix P0 = r.determined.select(r.P.array(), 0.0).matrix();
      const Matrix R = kind == kC ? Matrix(A * P0 + P0 * A.transpose() + Q)
                                  : Matrix(A * P0 * A.transpose() - P0 + Q);
      const double scale = (A.norm() * A.norm() + 1.0) * P0.norm() + Q.norm();
      EXPECT_LT(r.determined.select(R.array(), 0.0).matrix().norm(), 1e-13 * scale);
      if (kind == kD && determined > 0) {
        // Brute force: the determined entries are the limit of P_k = A P_{k-1} A^T + Q from
        // two different initial covariances (pair factors <= 0.65 per step).
        Matrix P1 = Matrix::Zero(n, n), P2 = test::RandomPsd(n, n, seed + 40);
        for (int k = 0; k < 150; ++k) {
          P1 = A * P1 * A.transpose() + Q;
          P2 = A * P2 * A.transpose() + Q;
        }
        for (int c = 0; c < n; ++c)
          for (int q = 0; q < n; ++q)
            if (r.determined(q, c)) {
              EXPECT_NEAR(P1(q, c), r.P(q, c), 1e-9 * (1.0 + std::abs(r.P(q, c))));
              EXPECT_NEAR(P2(q, c), r.P(q, c), 1e-9 * (1.0 + std::abs(r.P(q, c))));
            }
      }
    }
}

TEST(PartialSteadyState, StableModelGivesTheFullSolveBitwise) {
  // One block kernel: a complete partial steady state is the full solve, bit for bit.
  for (EquationKind kind : {kC, kD}) {
    Matrix A, Q;
    MixedStability(kind, 50, 13, 0.0, &A, &Q);
    const PartialSteadyStateSummary r = PartialSteadyState(kind, A, Q);
    ASSERT_EQ(r.status, Status::kSuccess) << r.message;
    ASSERT_TRUE(r.complete());
    Matrix P;
    ASSERT_EQ(SolveLyapunovBlockTriangular(kind, A, Q, &P).status, Status::kSuccess);
    EXPECT_EQ(r.P, P);
  }
}

}  // namespace
}  // namespace covprop
