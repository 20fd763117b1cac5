// Graphs of sparsity patterns (covprop/core/internal/graph.hpp).
#include "covprop/core/internal/graph.hpp"

#include <algorithm>
#include <cstddef>
#include <numeric>

namespace covprop::internal {

SparsityPattern NonzeroPattern(const Matrix& M) {
  const Eigen::Index n = M.cols(), rows = M.rows();
  SparsityPattern p;
  p.col_start.assign(static_cast<std::size_t>(n) + 1, 0);
  p.row.reserve(static_cast<std::size_t>(4 * n));
  for (Eigen::Index c = 0; c < n; ++c) {
    ForEachNonzero(M.data() + c * rows, rows,
                   [&](Eigen::Index r, double) { p.row.push_back(static_cast<int>(r)); });
    p.col_start[c + 1] = static_cast<int>(p.row.size());
  }
  return p;
}

DisjointSets::DisjointSets(int n) : parent_(static_cast<std::size_t>(n)) {
  std::iota(parent_.begin(), parent_.end(), 0);
}

int DisjointSets::Find(int x) {
  while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
  return x;
}

void DisjointSets::Unite(int a, int b) {
  a = Find(a), b = Find(b);
  if (a != b) parent_[std::max(a, b)] = std::min(a, b);
}

std::vector<std::vector<int>> DisjointSets::Sets() {
  std::vector<std::vector<int>> out;
  std::vector<int> slot(parent_.size(), -1);
  for (int v = 0; v < size(); ++v) {
    const int r = Find(v);
    if (slot[r] < 0) {
      slot[r] = static_cast<int>(out.size());
      out.emplace_back();
    }
    out[slot[r]].push_back(v);
  }
  return out;
}

StrongComponents StronglyConnectedComponents(const SparsityPattern& pattern) {
  const int n = pattern.n();
  const std::vector<int>& start = pattern.col_start;
  const std::vector<int>& row = pattern.row;
  StrongComponents s;
  s.block_of.assign(n, -1);  // -1: not completed (on the component stack once visited)
  std::vector<int> time(n, -1), low(n, 0);
  std::vector<int> component_stack, path, next;  // path: the search's current branch
  component_stack.reserve(n);
  int timestamp = 0, blocks = 0;
  auto visit = [&](int v) {
    time[v] = low[v] = timestamp++;
    component_stack.push_back(v);
    path.push_back(v);
    next.push_back(start[v]);
  };
  for (int root = 0; root < n; ++root) {
    if (time[root] >= 0) continue;
    visit(root);
    while (!path.empty()) {
      const int v = path.back();
      int q = next.back();
      const int end = start[v + 1];
      int w = -1;
      for (; q < end; ++q) {
        const int u = row[q];
        if (time[u] < 0) {
          w = u;
          ++q;
          break;
        }
        if (s.block_of[u] < 0) low[v] = std::min(low[v], time[u]);  // on the stack
      }
      next.back() = q;
      if (w >= 0) {
        visit(w);
        continue;
      }
      // v is finished: the head of a component when nothing below it reaches higher.
      path.pop_back();
      next.pop_back();
      if (low[v] == time[v]) {
        int u;
        do {
          u = component_stack.back();
          component_stack.pop_back();
          s.block_of[u] = blocks;
        } while (u != v);
        ++blocks;
      }
      if (!path.empty()) low[path.back()] = std::min(low[path.back()], low[v]);
    }
  }
  // Positions: components in completion order, nodes ascending within each (counting sort).
  s.block_start.assign(static_cast<std::size_t>(blocks) + 1, 0);
  for (int v = 0; v < n; ++v) ++s.block_start[s.block_of[v] + 1];
  for (int b = 0; b < blocks; ++b) s.block_start[b + 1] += s.block_start[b];
  s.permutation.resize(n);
  std::vector<int> fill(s.block_start.begin(), s.block_start.end() - 1);
  for (int v = 0; v < n; ++v) s.permutation[fill[s.block_of[v]]++] = v;
  return s;
}

std::vector<int> ContiguousComponents(const Matrix& M, Eigen::Index begin) {
  const Eigen::Index n = M.rows();
  std::vector<int> sizes;
  if (begin >= n) return sizes;
  begin = std::max<Eigen::Index>(begin, 0);
  // reach[i] = the largest state coupled to i (either direction) inside [begin, n).
  std::vector<Eigen::Index> reach(static_cast<std::size_t>(n), 0);
  for (Eigen::Index i = begin; i < n; ++i) reach[i] = i;
  for (Eigen::Index c = begin; c < n; ++c)
    ForEachNonzero(M.data() + c * n + begin, n - begin, [&](Eigen::Index k, double) {
      const Eigen::Index r = begin + k;
      if (r == c) return;
      const Eigen::Index lo = std::min(r, c), hi = std::max(r, c);
      reach[lo] = std::max(reach[lo], hi);
    });
  // Sweep: a range ends at i when no state from its start on reaches beyond i.
  Eigen::Index first = begin, far = begin;
  for (Eigen::Index i = begin; i < n; ++i) {
    far = std::max(far, reach[i]);
    if (far == i) {
      sizes.push_back(static_cast<int>(i + 1 - first));
      first = i + 1;
      far = i + 1;
    }
  }
  return sizes;
}

}  // namespace covprop::internal
