// Block structure of the block-triangular solver: options, nonzero scans, the BTF permutation,
// the flop estimate of the auto rule, the spectrum by blocks. docs/block-triangular.md.
#include "covprop/solvers/internal/block_triangular_structure.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "covprop/core/error.hpp"
#include "covprop/solvers/internal/schur.hpp"

namespace covprop {

using Eigen::Index;

bool BlockTriangularOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(singularity_tolerance >= 0.0 && singularity_tolerance < 1.0))
    return fail("singularity_tolerance must be in [0, 1) (0 = default)");
  if (num_threads < 0) return fail("num_threads must be >= 0 (0 = all cores)");
  return true;
}

int BlockStructure::MaxBlockSize() const {
  int m = 0;
  for (int b = 0; b < num_blocks(); ++b) m = std::max(m, BlockSize(b));
  return m;
}

namespace internal {

void ScanNonzeros(const Eigen::Ref<const Matrix>& M, Nonzeros* z) {
  const Index rows = M.rows(), cols = M.cols();
  z->pattern.col_start.assign(cols + 1, 0);
  z->pattern.row.clear();
  z->val.clear();
  for (Index c = 0; c < cols; ++c) {
    ForEachNonzero(M.data() + c * M.outerStride(), rows, [&](Index r, double v) {
      z->pattern.row.push_back(static_cast<int>(r));
      z->val.push_back(v);
    });
    z->pattern.col_start[c + 1] = static_cast<int>(z->pattern.row.size());
  }
}

void RequireFiniteNonzeros(const Nonzeros& z, const char* name) {
  const std::vector<int>& start = z.pattern.col_start;
  const int cols = static_cast<int>(start.size()) - 1;
  for (int c = 0; c < cols; ++c)
    for (int q = start[c]; q < start[c + 1]; ++q)
      if (!std::isfinite(z.val[q]))
        throw InputError(std::string(name) + " has a non-finite entry at (" +
                         std::to_string(z.pattern.row[q] + 1) + ", " + std::to_string(c + 1) +
                         ")");
}

bool IsSymmetricFromNonzeros(const Eigen::Ref<const Matrix>& Q, const Nonzeros& z) {
  const int n = static_cast<int>(Q.rows());
  for (int c = 0; c < n; ++c)
    for (int q = z.pattern.col_start[c]; q < z.pattern.col_start[c + 1]; ++q)
      if (Q(c, z.pattern.row[q]) != z.val[q]) return false;
  return true;
}

BlockStructure StructureFromPattern(const SparsityPattern& pattern) {
  StrongComponents c = StronglyConnectedComponents(pattern);
  BlockStructure s;
  s.n = pattern.n();
  s.permutation = std::move(c.permutation);
  s.block_start = std::move(c.block_start);
  s.block_of_state = std::move(c.block_of);
  return s;
}

namespace {

// Distinct off-diagonal block couplings: coupling[i] = blocks k > i with A_ik != 0 (sorted).
std::vector<std::vector<int>> BlockCoupling(const BlockStructure& s, const SparsityPattern& pat) {
  const int K = s.num_blocks();
  std::vector<std::vector<int>> coupling(K);
  for (int c = 0; c < s.n; ++c) {
    const int bc = s.block_of_state[c];
    for (int q = pat.col_start[c]; q < pat.col_start[c + 1]; ++q) {
      const int br = s.block_of_state[pat.row[q]];
      if (br != bc) coupling[br].push_back(bc);
    }
  }
  for (auto& v : coupling) {
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
  }
  return coupling;
}

}  // namespace

double EstimateFlopsFromPattern(const BlockStructure& s, const SparsityPattern& pattern) {
  const int K = s.num_blocks();
  if (K <= 0) return 0.0;
  const auto coupling = BlockCoupling(s, pattern);
  // Upper bound that ignores structural zeros of P: every pair i <= j costs a small
  // Sylvester solve (~ m_i m_j (m_i + m_j)) plus its forcing products
  // (2 m_i m_j sum_{k in D(i)} m_k + 2 m_i m_j sum_{l in D(j)} m_l); every diagonal block a
  // Schur form (~ 25 m^3). Sums over j >= i are done with suffix sums: O(K + couplings).
  std::vector<double> m(K), c(K);
  for (int b = 0; b < K; ++b) {
    m[b] = s.BlockSize(b);
    double sum = 0;
    for (int k : coupling[b]) sum += s.BlockSize(k);
    c[b] = sum;
  }
  double flops = 0, suffix_m = 0, suffix_m2 = 0;
  for (int i = K - 1; i >= 0; --i) {
    suffix_m += m[i];
    suffix_m2 += m[i] * m[i];
    flops += 25.0 * m[i] * m[i] * m[i];
    // sum_{j >= i} m_i m_j (m_i + m_j) + 2 m_i m_j (c_i + c_j)  (upper bound c_j <= n)
    flops += m[i] * m[i] * suffix_m + m[i] * suffix_m2 + 2.0 * m[i] * c[i] * suffix_m;
  }
  double prefix_m = 0;
  for (int j = 0; j < K; ++j) {
    prefix_m += m[j];
    flops += 2.0 * m[j] * c[j] * prefix_m;
  }
  return flops;
}

void RequireSquare(const Matrix& A) {
  if (A.rows() != A.cols())
    throw InputError("A must be square (it is " + std::to_string(A.rows()) + " x " +
                     std::to_string(A.cols()) + ")");
}

void RequireValid(const BlockTriangularOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InputError("BlockTriangularOptions: " + error);
}

double PairTolerance(const BlockTriangularOptions& options, int n) {
  return options.singularity_tolerance > 0
             ? options.singularity_tolerance
             : 64.0 * std::max(n, 1) * std::numeric_limits<double>::epsilon();
}

}  // namespace internal

BlockStructure AnalyzeBlockStructure(const Matrix& A) {
  internal::RequireSquare(A);
  return internal::StructureFromPattern(internal::NonzeroPattern(A));
}

BlockStructure AnalyzeBlockStructure(const Matrix& A, double* estimated_flops) {
  internal::RequireSquare(A);
  const internal::SparsityPattern pattern = internal::NonzeroPattern(A);
  BlockStructure s = internal::StructureFromPattern(pattern);
  if (estimated_flops) *estimated_flops = internal::EstimateFlopsFromPattern(s, pattern);
  return s;
}

double EstimateBlockSolverFlops(const BlockStructure& s, const Matrix& A) {
  return internal::EstimateFlopsFromPattern(s, internal::NonzeroPattern(A));
}

bool BlockEigenvalues(const Matrix& A, const BlockStructure& s, ComplexVector* eigenvalues,
                      std::string* error) {
  if (A.rows() != A.cols() || s.n != A.rows())
    throw InputError("BlockEigenvalues: A and the block structure do not match");
  eigenvalues->resize(s.n);
  for (int b = 0; b < s.num_blocks(); ++b) {
    const int m = s.BlockSize(b), start = s.block_start[b];
    if (m == 1) {
      (*eigenvalues)(start) = A(s.permutation[start], s.permutation[start]);
      continue;
    }
    Matrix D(m, m);
    for (int c = 0; c < m; ++c)
      for (int r = 0; r < m; ++r) D(r, c) = A(s.permutation[start + r], s.permutation[start + c]);
    internal::RealSchurForm schur;
    if (!internal::ComputeRealSchur(D, &schur, error, false)) return false;
    eigenvalues->segment(start, m) = schur.eigenvalues;
  }
  return true;
}

}  // namespace covprop
