#pragma once
/// \file
/// Graphs of matrix sparsity patterns: the one copy of the structure analysis that the solvers
/// share (block-triangular form, PSD test by components, independent state groups, the
/// propagation partition). Internal. An entry (r, c), r != c, is an edge of the graph; exact
/// zeros define the pattern (-0.0 is a zero, NaN a nonzero). The math is in
/// docs/block-triangular.md#permutation.

#include <cstdint>
#include <cstring>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "covprop/core/types.hpp"

namespace covprop::internal {

/// Compressed-column pattern of an n x n matrix: the rows of column c are
/// row[col_start[c] .. col_start[c + 1]), ascending when made by NonzeroPattern.
struct SparsityPattern {
  std::vector<int> col_start{0};  // n + 1
  std::vector<int> row;           // one per entry
  int n() const { return static_cast<int>(col_start.size()) - 1; }
};

/// True when the 16 doubles at x hold a nonzero (-0.0 counts as zero): the OR of their bit
/// patterns without the sign bit. Branch-free, so a mostly-zero matrix is scanned near memory
/// speed.
inline bool AnyNonzero16(const double* x) {
#if defined(__SSE2__)
  __m128i acc = _mm_setzero_si128();
  for (int t = 0; t < 16; t += 2)
    acc = _mm_or_si128(acc, _mm_loadu_si128(reinterpret_cast<const __m128i*>(x + t)));
  acc = _mm_slli_epi64(acc, 1);  // drop the sign bits
  return _mm_movemask_epi8(_mm_cmpeq_epi8(acc, _mm_setzero_si128())) != 0xFFFF;
#else
  std::uint64_t bits[16];
  std::memcpy(bits, x, sizeof bits);
  std::uint64_t acc = 0;
  for (int t = 0; t < 16; ++t) acc |= bits[t];
  return (acc << 1) != 0;
#endif
}

/// Calls f(r, value) for every nonzero of the column col[0 .. rows), in order; runs of 16
/// zeros are skipped with one AnyNonzero16 test.
template <class F>
inline void ForEachNonzero(const double* col, Eigen::Index rows, F&& f) {
  Eigen::Index r = 0;
  for (; r + 16 <= rows; r += 16) {
    if (!AnyNonzero16(col + r)) continue;
    for (int t = 0; t < 16; ++t)
      if (col[r + t] != 0.0) f(r + t, col[r + t]);
  }
  for (; r < rows; ++r)
    if (col[r] != 0.0) f(r, col[r]);
}

/// The exact nonzeros of the square matrix M (diagonal included), one pass.
SparsityPattern NonzeroPattern(const Matrix& M);

/// Union-find over the nodes 0..n-1 (path halving; the smaller root wins, so the root of a set
/// is its smallest node): connected components of an undirected graph, edge by edge.
class DisjointSets {
 public:
  explicit DisjointSets(int n);
  int size() const { return static_cast<int>(parent_.size()); }
  int Find(int x);
  void Unite(int a, int b);
  /// The sets in the order of their smallest node, each ascending.
  std::vector<std::vector<int>> Sets();

 private:
  std::vector<int> parent_;
};

/// Strongly connected components of a directed graph, in block-triangular order.
struct StrongComponents {
  /// permutation[k] = node at position k; the nodes of a component are consecutive and
  /// ascending.
  std::vector<int> permutation;
  /// Component b occupies positions block_start[b] .. block_start[b + 1] - 1 (size
  /// num_blocks() + 1; {0} for no nodes).
  std::vector<int> block_start{0};
  /// block_of[v] = component of node v.
  std::vector<int> block_of;
  int num_blocks() const { return static_cast<int>(block_start.size()) - 1; }
};

/// Strongly connected components of the graph with an edge c -> r for every entry (r, c),
/// r != c, of the pattern (Tarjan's depth-first search, iterative: roots 0..n-1, each column's
/// rows in stored order; a component is numbered when it is completed). A component is
/// completed only after every component it reaches, so block_of[r] <= block_of[c] for every
/// entry: the symmetric permutation makes the matrix block upper triangular with irreducible
/// diagonal blocks. This is the order SuiteSparse BTF's btf_strongcomp gives (same search,
/// same numbering, nodes ascending within a block).
StrongComponents StronglyConnectedComponents(const SparsityPattern& pattern);

/// Sizes of the finest partition of the states [begin, n) of the square M into consecutive
/// ranges such that no nonzero M(r, c), r != c, with r, c >= begin joins two ranges (the
/// contiguous connected components of the trailing principal submatrix; M is block diagonal
/// there in these ranges). Empty when begin >= n.
std::vector<int> ContiguousComponents(const Matrix& M, Eigen::Index begin);

}  // namespace covprop::internal
