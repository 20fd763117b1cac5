// Graph primitives of core (covprop/core/internal/graph.hpp): nonzero patterns, union-find
// components, strongly connected components in block-triangular order, contiguous components.
// References: hand-worked small graphs and brute-force reachability (transitive closure).
#include "covprop/core/internal/graph.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace covprop::internal {
namespace {

// Pattern of the n x n matrix with the given (row, col) entries.
SparsityPattern PatternOf(int n, const std::vector<std::pair<int, int>>& entries) {
  Matrix M = Matrix::Zero(n, n);
  for (const auto& [r, c] : entries) M(r, c) = 1.0;
  return NonzeroPattern(M);
}

Matrix RandomPattern(int n, double density, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Matrix M = Matrix::Zero(n, n);
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < n; ++r)
      if (u(rng) < density) M(r, c) = u(rng) - 0.5;
  return M;
}

// reach(a, b): b is reachable from a along edges c -> r (entry (r, c)), a reaches itself.
std::vector<std::vector<char>> Reachability(const Matrix& M) {
  const int n = static_cast<int>(M.rows());
  std::vector<std::vector<char>> reach(n, std::vector<char>(n, 0));
  for (int a = 0; a < n; ++a) reach[a][a] = 1;
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < n; ++r)
      if (M(r, c) != 0.0) reach[c][r] = 1;
  for (int k = 0; k < n; ++k)  // Floyd-Warshall closure
    for (int a = 0; a < n; ++a)
      if (reach[a][k])
        for (int b = 0; b < n; ++b)
          if (reach[k][b]) reach[a][b] = 1;
  return reach;
}

TEST(Graph, NonzeroPatternIsExact) {
  // 20 rows: one full 16-entry run and a tail. -0.0 is a zero, NaN and denormals are not.
  Matrix M = Matrix::Zero(20, 2);
  M(3, 0) = -0.0;
  M(5, 0) = std::numeric_limits<double>::quiet_NaN();
  M(15, 0) = std::numeric_limits<double>::denorm_min();
  M(19, 0) = -2.0;
  M(0, 1) = 1.0;
  const SparsityPattern p = NonzeroPattern(M);
  EXPECT_EQ(p.col_start, (std::vector<int>{0, 3, 4}));
  EXPECT_EQ(p.row, (std::vector<int>{5, 15, 19, 0}));
  const SparsityPattern empty = NonzeroPattern(Matrix(0, 0));
  EXPECT_EQ(empty.n(), 0);
  EXPECT_TRUE(empty.row.empty());
}

TEST(Graph, DisjointSetsKnownComponents) {
  DisjointSets sets(7);
  sets.Unite(5, 2);
  sets.Unite(6, 4);
  sets.Unite(2, 6);
  sets.Unite(1, 1);  // a self-loop changes nothing
  // Roots are the smallest members; sets in the order of their smallest member.
  EXPECT_EQ(sets.Find(6), 2);
  EXPECT_EQ(sets.Find(4), 2);
  EXPECT_EQ(sets.Find(1), 1);
  EXPECT_EQ(sets.Sets(),
            (std::vector<std::vector<int>>{{0}, {1}, {2, 4, 5, 6}, {3}}));
  EXPECT_TRUE(DisjointSets(0).Sets().empty());
  EXPECT_EQ(DisjointSets(1).Sets(), (std::vector<std::vector<int>>{{0}}));
}

TEST(Graph, DisjointSetsGiveIndependentConnectedGroups) {
  // Random symmetric patterns: no entry joins two sets (independence), and every set is
  // connected (mutually reachable through the entries).
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const int n = 5 + 3 * static_cast<int>(seed);
    Matrix M = RandomPattern(n, 1.5 / n, seed);
    M += M.transpose().eval();
    DisjointSets sets(n);
    for (int c = 0; c < n; ++c)
      for (int r = 0; r < c; ++r)
        if (M(r, c) != 0.0) sets.Unite(r, c);
    const auto groups = sets.Sets();
    std::vector<int> group_of(n, -1);
    for (int g = 0; g < static_cast<int>(groups.size()); ++g)
      for (int v : groups[g]) {
        EXPECT_EQ(group_of[v], -1);  // a partition
        group_of[v] = g;
      }
    const auto reach = Reachability(M);
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) {
        if (M(a, b) != 0.0) EXPECT_EQ(group_of[a], group_of[b]);
        EXPECT_EQ(reach[a][b] != 0, group_of[a] == group_of[b]) << a << " " << b;
      }
    for (std::size_t g = 1; g < groups.size(); ++g)
      EXPECT_LT(groups[g - 1].front(), groups[g].front());
  }
}

TEST(Graph, StrongComponentsOfASmallGraph) {
  // Entries (1,0), (0,1): 0 <-> 1; (2,1): 1 -> 2; 3 alone (diagonal only). The search from 0
  // reaches 1, then 2, which completes first (block 0); then {0, 1} (block 1); then {3}.
  const SparsityPattern p = PatternOf(4, {{1, 0}, {0, 1}, {2, 1}, {3, 3}, {0, 0}});
  const StrongComponents s = StronglyConnectedComponents(p);
  EXPECT_EQ(s.num_blocks(), 3);
  EXPECT_EQ(s.permutation, (std::vector<int>{2, 0, 1, 3}));
  EXPECT_EQ(s.block_start, (std::vector<int>{0, 1, 3, 4}));
  EXPECT_EQ(s.block_of, (std::vector<int>{1, 1, 0, 2}));
  // A 3-cycle 0 -> 2 -> 1 -> 0 driven by 3 (3 -> 0): one block {0, 1, 2}, ascending, then {3}.
  const StrongComponents c =
      StronglyConnectedComponents(PatternOf(4, {{2, 0}, {1, 2}, {0, 1}, {0, 3}}));
  EXPECT_EQ(c.permutation, (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(c.block_start, (std::vector<int>{0, 3, 4}));
}

TEST(Graph, StrongComponentsEmptySingletonAndChain) {
  const StrongComponents e = StronglyConnectedComponents(SparsityPattern{});
  EXPECT_EQ(e.num_blocks(), 0);
  EXPECT_EQ(e.block_start, std::vector<int>{0});
  EXPECT_TRUE(e.permutation.empty());
  const StrongComponents one = StronglyConnectedComponents(PatternOf(1, {}));
  EXPECT_EQ(one.block_start, (std::vector<int>{0, 1}));
  EXPECT_EQ(one.permutation, std::vector<int>{0});
  // A long chain 0 -> 1 -> ... -> n-1 (entries (k+1, k)): the search goes n deep (iterative:
  // no recursion), the last node completes first, so the order is reversed.
  const int n = 200000;
  SparsityPattern chain;
  chain.col_start.resize(n + 1);
  for (int k = 0; k < n; ++k) {
    chain.col_start[k] = static_cast<int>(chain.row.size());
    if (k + 1 < n) chain.row.push_back(k + 1);
  }
  chain.col_start[n] = static_cast<int>(chain.row.size());
  const StrongComponents s = StronglyConnectedComponents(chain);
  ASSERT_EQ(s.num_blocks(), n);
  for (int k = 0; k < n; ++k) {
    ASSERT_EQ(s.permutation[k], n - 1 - k);
    ASSERT_EQ(s.block_of[k], n - 1 - k);
  }
}

TEST(Graph, StrongComponentsAreReachabilityClassesInTopologicalOrder) {
  for (unsigned seed = 1; seed <= 40; ++seed) {
    const int n = 1 + static_cast<int>(seed) * 2;
    const Matrix M = RandomPattern(n, (seed % 5 + 1) * 0.4 / n, seed);
    const StrongComponents s = StronglyConnectedComponents(NonzeroPattern(M));
    ASSERT_EQ(s.block_start.front(), 0);
    ASSERT_EQ(s.block_start.back(), n);
    const auto reach = Reachability(M);
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b)
        EXPECT_EQ(s.block_of[a] == s.block_of[b], reach[a][b] && reach[b][a]) << a << " " << b;
    // Topological: every entry (r, c) has block(r) <= block(c) (block upper triangular).
    for (int c = 0; c < n; ++c)
      for (int r = 0; r < n; ++r)
        if (M(r, c) != 0.0) EXPECT_LE(s.block_of[r], s.block_of[c]);
    // Positions: blocks consecutive, ascending inside, consistent with block_of.
    for (int b = 0; b < s.num_blocks(); ++b)
      for (int k = s.block_start[b]; k < s.block_start[b + 1]; ++k) {
        EXPECT_EQ(s.block_of[s.permutation[k]], b);
        if (k > s.block_start[b]) EXPECT_LT(s.permutation[k - 1], s.permutation[k]);
      }
  }
}

TEST(Graph, ContiguousComponentsOfKnownPatterns) {
  // States 0..7: 0-1 coupled, 2 alone, 3 reaches 5 (so 3..5 is one range), 6 alone, 7 alone.
  Matrix M = Matrix::Identity(8, 8);
  M(1, 0) = 0.5;
  M(3, 5) = -1.0;
  EXPECT_EQ(ContiguousComponents(M, 0), (std::vector<int>{2, 1, 3, 1, 1}));
  // From 2 on, entries into the lead part (rows/columns < begin) do not count.
  M(7, 1) = 2.0;
  EXPECT_EQ(ContiguousComponents(M, 2), (std::vector<int>{1, 3, 1, 1}));
  M(7, 2) = 2.0;  // now 2 reaches 7: one range
  EXPECT_EQ(ContiguousComponents(M, 2), std::vector<int>{6});
  EXPECT_TRUE(ContiguousComponents(M, 8).empty());
  EXPECT_TRUE(ContiguousComponents(Matrix(0, 0), 0).empty());
  EXPECT_EQ(ContiguousComponents(Matrix::Zero(3, 3), 0), (std::vector<int>{1, 1, 1}));
  EXPECT_EQ(ContiguousComponents(Matrix::Ones(40, 40), 0), std::vector<int>{40});
}

TEST(Graph, ContiguousComponentsAreTheFinestBlockDiagonalRanges) {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const int n = 10 + static_cast<int>(seed) * 3, begin = static_cast<int>(seed) % 4;
    const Matrix M = RandomPattern(n, 0.6 / n, seed + 100);
    const std::vector<int> sizes = ContiguousComponents(M, begin);
    std::vector<int> range_of(n, -1);
    int start = begin;
    for (int g = 0; g < static_cast<int>(sizes.size()); ++g) {
      for (int k = 0; k < sizes[g]; ++k) range_of[start + k] = g;
      start += sizes[g];
    }
    ASSERT_EQ(start, n);
    // Block diagonal: no entry joins two ranges.
    for (int c = begin; c < n; ++c)
      for (int r = begin; r < n; ++r)
        if (M(r, c) != 0.0) EXPECT_EQ(range_of[r], range_of[c]);
    // Finest: every split point inside a range is crossed by some entry.
    for (int p = begin + 1; p < n; ++p) {
      if (range_of[p] != range_of[p - 1]) continue;
      bool crossed = false;
      for (int c = begin; c < n && !crossed; ++c)
        for (int r = begin; r < n && !crossed; ++r)
          crossed = M(r, c) != 0.0 && std::min(r, c) < p && std::max(r, c) >= p;
      EXPECT_TRUE(crossed) << "split " << p;
    }
  }
}

}  // namespace
}  // namespace covprop::internal
