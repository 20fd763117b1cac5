// Block-triangular (BTF) Lyapunov/Stein solver and partial steady state. The recurrences and
// the steady-state rule are in docs/block-triangular.md.
//
// Organisation: a symbolic pass over the pairs of diagonal blocks (i <= j) decides which
// blocks of P are structurally nonzero, which are determined (partial steady state) and at
// which "level" each can be computed (1 + the highest level it depends on). The numeric pass
// then runs level by level, every block of a level in parallel; each block is summed in a
// fixed order, so the result does not depend on the thread count.
#include "covprop/solvers/block_triangular.hpp"

#include <btf.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <Eigen/Cholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "covprop/core/validation.hpp"
#include "covprop/solvers/internal/schur.hpp"
#include "covprop/solvers/internal/triangular.hpp"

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

namespace {

using Clock = std::chrono::steady_clock;

std::string Num(double v, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string ComplexString(std::complex<double> z) {
  if (z.imag() == 0.0) return Num(z.real(), 6);
  return Num(z.real(), 6) + (z.imag() < 0 ? "-" : "+") + Num(std::abs(z.imag()), 6) + "i";
}

// Pattern of A in compressed columns (exact nonzeros), for BTF and the block coupling.
struct Pattern {
  std::vector<int> col_start;  // n+1
  std::vector<int> row;        // nnz
};

Pattern PatternOf(const Matrix& A) {
  const Index n = A.rows();
  Pattern p;
  p.col_start.assign(n + 1, 0);
  p.row.reserve(static_cast<std::size_t>(4 * n));
  for (Index c = 0; c < n; ++c) {
    const double* col = A.data() + c * n;
    for (Index r = 0; r < n; ++r)
      if (col[r] != 0.0) p.row.push_back(static_cast<int>(r));
    p.col_start[c + 1] = static_cast<int>(p.row.size());
  }
  return p;
}

BlockStructure StructureFromPattern(int n, const Pattern& pat) {
  BlockStructure s;
  s.n = n;
  s.permutation.assign(n, 0);
  s.block_start.assign(n + 1, 0);
  s.block_of_state.assign(n, 0);
  if (n == 0) {
    s.block_start.assign(1, 0);
    return s;
  }
  std::vector<int> ap(pat.col_start), ai(pat.row), work(4 * static_cast<std::size_t>(n));
  if (ai.empty()) ai.push_back(0);  // BTF reads nothing, but wants a valid pointer
  const int nblocks =
      btf_strongcomp(n, ap.data(), ai.data(), nullptr, s.permutation.data(),
                     s.block_start.data(), work.data());
  s.block_start.resize(nblocks + 1);
  for (int b = 0; b < nblocks; ++b)
    for (int k = s.block_start[b]; k < s.block_start[b + 1]; ++k)
      s.block_of_state[s.permutation[k]] = b;
  return s;
}

}  // namespace

BlockStructure AnalyzeBlockStructure(const Matrix& A) {
  if (A.rows() != A.cols())
    throw std::invalid_argument("A must be square (it is " + std::to_string(A.rows()) + " x " +
                                std::to_string(A.cols()) + ")");
  return StructureFromPattern(static_cast<int>(A.rows()), PatternOf(A));
}

namespace {

// Distinct off-diagonal block couplings: coupling[i] = blocks k > i with A_ik != 0 (sorted).
std::vector<std::vector<int>> BlockCoupling(const BlockStructure& s, const Pattern& pat) {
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

double EstimateBlockSolverFlops(const BlockStructure& s, const Matrix& A) {
  const int K = s.num_blocks();
  if (K <= 0) return 0.0;
  const auto coupling = BlockCoupling(s, PatternOf(A));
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

bool BlockEigenvalues(const Matrix& A, const BlockStructure& s, ComplexVector* eigenvalues,
                      std::string* error) {
  if (A.rows() != A.cols() || s.n != A.rows())
    throw std::invalid_argument("BlockEigenvalues: A and the block structure do not match");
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

bool IsPositiveSemidefiniteByComponents(const Matrix& Q, double delta) {
  const Index n = Q.rows();
  if (n == 0) return true;
  if (delta < 0)
    delta = 64.0 * n * std::numeric_limits<double>::epsilon() *
            Q.cwiseAbs().colwise().sum().maxCoeff();
  // Union-find over the nonzeros of the upper triangle.
  std::vector<Index> parent(n);
  std::iota(parent.begin(), parent.end(), Index{0});
  auto find = [&](Index x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (Index c = 0; c < n; ++c)
    for (Index r = 0; r < c; ++r)
      if (Q(r, c) != 0.0) {
        const Index a = find(r), b = find(c);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
      }
  std::vector<std::vector<Index>> members(n);
  for (Index i = 0; i < n; ++i) members[find(i)].push_back(i);
  for (const auto& m : members) {
    if (m.empty()) continue;
    if (m.size() == 1) {
      if (!(Q(m[0], m[0]) + delta > 0.0)) return false;
      continue;
    }
    const Index k = static_cast<Index>(m.size());
    Matrix S(k, k);
    for (Index c = 0; c < k; ++c)
      for (Index r = 0; r < k; ++r) S(r, c) = Q(m[r], m[c]);
    S.diagonal().array() += delta;
    Eigen::LLT<Eigen::Ref<Matrix>> llt(S);
    if (llt.info() != Eigen::Success) return false;
  }
  return true;
}

namespace {

// Mode of the core: the full equation (every block, uniqueness checked by the caller) or the
// partial steady state (only the blocks that converge).
enum class Mode { kFull, kPartial };

// Diagonal block data: the block of A, its real Schur form, eigenvalue bounds.
struct DiagonalBlock {
  Matrix A;         // A_ii
  Matrix T, U;      // A_ii = U T U^T (U empty for 1x1 blocks: U = 1)
  double max_re = 0, max_abs = 0;
};

class BlockCore {
 public:
  BlockCore(EquationKind kind, const BlockTriangularOptions& options, const Matrix& A)
      : kind_(kind), options_(options), A_(A) {}

  /// BTF, block coupling, Schur forms. False (and error) on a Schur failure.
  bool Analyze(const BlockStructure* given, std::string* error);
  /// Eigenvalues in block order.
  const ComplexVector& eigenvalues() const { return eigenvalues_; }
  const BlockStructure& structure() const { return s_; }
  const Pattern& pattern() const { return pattern_; }

  /// Symbolic pass + numeric pass. Fills Pp (permuted order; NaN for undetermined blocks in
  /// partial mode) and, in partial mode, block_det_.
  bool Solve(Mode mode, const Matrix& Q, Matrix* Pp, std::string* error);
  /// Determined flag of block pair (i, j) (after Solve).
  bool Determined(int i, int j) const { return det_[Sym(i, j)] != 0; }

 private:
  bool Continuous() const { return kind_ == EquationKind::kContinuous; }
  // Pair indices, column-major (the symbolic pass walks i for fixed j: contiguous).
  std::size_t Sym(int i, int j) const {
    return i <= j ? static_cast<std::size_t>(j) * K_ + i : static_cast<std::size_t>(i) * K_ + j;
  }
  std::size_t Idx(int i, int j) const { return static_cast<std::size_t>(j) * K_ + i; }
  int Start(int b) const { return s_.block_start[b]; }
  int Size(int b) const { return s_.block_start[b + 1] - s_.block_start[b]; }
  bool PairStable(int i, int j) const;
  Matrix QBlock(const Matrix& Q, int i, int j) const;
  void SolvePair(int i, int j, const Matrix& Q, Matrix* Pp, Matrix* Vp) const;
  void SolveV(int k, int j, const Matrix* Pp, Matrix* Vp) const;
  void SolveKernel(int i, int j, Matrix* C) const;
  template <typename F>
  void ParallelFor(std::size_t count, F&& f) const;

  EquationKind kind_;
  BlockTriangularOptions options_;
  const Matrix& A_;
  Pattern pattern_;
  BlockStructure s_;
  int K_ = 0;
  double tau_ = 0;
  std::vector<DiagonalBlock> diag_;
  // off_[i] = (k, A_ik) for the blocks k > i coupled to i, ascending k.
  std::vector<std::vector<std::pair<int, Matrix>>> off_;
  ComplexVector eigenvalues_;
  // Symbolic results on pairs (upper index for P, full index for V).
  std::vector<char> nz_, det_, vnz_, vdet_;
  std::vector<int> level_, vlevel_;
};

template <typename F>
void BlockCore::ParallelFor(std::size_t count, F&& f) const {
  if (count == 0) return;
  if (options_.num_threads == 1 || count == 1) {
    for (std::size_t t = 0; t < count; ++t) f(t);
    return;
  }
  auto body = [&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t t = r.begin(); t != r.end(); ++t) f(t);
                      });
  };
  if (options_.num_threads > 1) {
    tbb::task_arena arena(options_.num_threads);
    arena.execute(body);
  } else {
    body();
  }
}

bool BlockCore::Analyze(const BlockStructure* given, std::string* error) {
  const int n = static_cast<int>(A_.rows());
  pattern_ = PatternOf(A_);
  s_ = given ? *given : StructureFromPattern(n, pattern_);
  if (static_cast<int>(s_.permutation.size()) != n || s_.n != n)
    throw std::invalid_argument("block structure does not belong to A (size mismatch)");
  K_ = s_.num_blocks();
  const double eps = std::numeric_limits<double>::epsilon();
  tau_ = options_.singularity_tolerance > 0 ? options_.singularity_tolerance
                                            : 64.0 * std::max(n, 1) * eps;
  const auto coupling = BlockCoupling(s_, pattern_);
  off_.assign(K_, {});
  diag_.assign(K_, {});
  for (int i = 0; i < K_; ++i) {
    const int mi = Size(i);
    for (int k : coupling[i]) {
      Matrix B(mi, Size(k));
      for (int c = 0; c < Size(k); ++c)
        for (int r = 0; r < mi; ++r)
          B(r, c) = A_(s_.permutation[Start(i) + r], s_.permutation[Start(k) + c]);
      off_[i].emplace_back(k, std::move(B));
    }
  }
  std::vector<std::string> errors(K_);
  std::vector<ComplexVector> eig(K_);
  ParallelFor(static_cast<std::size_t>(K_), [&](std::size_t t) {
    const int b = static_cast<int>(t);
    DiagonalBlock& d = diag_[b];
    const int m = Size(b);
    d.A.resize(m, m);
    for (int c = 0; c < m; ++c)
      for (int r = 0; r < m; ++r)
        d.A(r, c) = A_(s_.permutation[Start(b) + r], s_.permutation[Start(b) + c]);
    if (m == 1) {
      d.T = d.A;
      eig[b] = ComplexVector::Constant(1, d.A(0, 0));
    } else {
      internal::RealSchurForm schur;
      if (!internal::ComputeRealSchur(d.A, &schur, &errors[b], true)) return;
      d.T = std::move(schur.T);
      d.U = std::move(schur.U);
      eig[b] = schur.eigenvalues;
    }
    d.max_re = eig[b].real().maxCoeff();
    d.max_abs = eig[b].cwiseAbs().maxCoeff();
  });
  eigenvalues_.resize(n);
  for (int b = 0; b < K_; ++b) {
    if (!errors[b].empty()) {
      *error = "Schur decomposition of diagonal block " + std::to_string(b) + " failed: " +
               errors[b];
      return false;
    }
    eigenvalues_.segment(Start(b), Size(b)) = eig[b];
  }
  return true;
}

bool BlockCore::PairStable(int i, int j) const {
  const DiagonalBlock &a = diag_[i], &b = diag_[j];
  if (Continuous()) return a.max_re + b.max_re < -tau_ * std::max(a.max_abs, b.max_abs);
  const double prod = a.max_abs * b.max_abs;
  return prod < 1.0 - tau_ * std::max(1.0, prod);
}

Matrix BlockCore::QBlock(const Matrix& Q, int i, int j) const {
  Matrix B(Size(i), Size(j));
  for (int c = 0; c < Size(j); ++c)
    for (int r = 0; r < Size(i); ++r)
      B(r, c) = Q(s_.permutation[Start(i) + r], s_.permutation[Start(j) + c]);
  return B;
}

// On entry C = Q_ij + forcing; on exit the block P_ij solving
// A_ii X + X A_jj^T = -C (continuous) or A_ii X A_jj^T - X = -C (discrete).
void BlockCore::SolveKernel(int i, int j, Matrix* C) const {
  const DiagonalBlock &a = diag_[i], &b = diag_[j];
  if (C->rows() == 1 && C->cols() == 1) {
    const double ti = a.T(0, 0), tj = b.T(0, 0);
    // fma: 1 - t_i t_j with one rounding (cancellation for |t| near 1 would cost digits).
    (*C)(0, 0) = Continuous() ? -(*C)(0, 0) / (ti + tj) : (*C)(0, 0) / std::fma(-ti, tj, 1.0);
    return;
  }
  // Schur basis: Y = U_i^T (-C) U_j.
  Matrix Y = -*C;
  if (a.U.size()) Y = a.U.transpose() * Y;
  if (b.U.size()) Y = Y * b.U;
  if (i == j) {
    Y = (0.5 * (Y + Y.transpose())).eval();  // eval: no transpose aliasing
    if (Continuous()) internal::SolveLyapunovTriangular(a.T, Y, true);
    else internal::SolveSteinTriangular(a.T, Y, true);
  } else {
    if (Continuous()) internal::SolveSylvesterTriangular(a.T, b.T, Y);
    else internal::SolveSteinSylvesterTriangular(a.T, b.T, Y);
  }
  if (a.U.size()) Y = a.U * Y;
  if (b.U.size()) Y = Y * b.U.transpose();
  if (i == j) Y = (0.5 * (Y + Y.transpose())).eval();  // eval: no transpose aliasing
  *C = std::move(Y);
}

void BlockCore::SolvePair(int i, int j, const Matrix& Q, Matrix* Pp, Matrix* Vp) const {
  const int mi = Size(i), mj = Size(j);
  Matrix C = QBlock(Q, i, j);
  if (Continuous()) {
    // C += sum_{k in D(i)} A_ik P_kj (+ its transpose for i == j, else + sum_l P_il A_jl^T).
    Matrix M = Matrix::Zero(mi, mj);
    for (const auto& [k, Aik] : off_[i])
      if (nz_[Sym(k, j)]) M.noalias() += Aik * Pp->block(Start(k), Start(j), Size(k), mj);
    if (i == j) {
      C += M + M.transpose();
    } else {
      C += M;
      for (const auto& [l, Ajl] : off_[j])
        if (nz_[Sym(i, l)])
          C.noalias() += Pp->block(Start(i), Start(l), mi, Size(l)) * Ajl.transpose();
    }
  } else {
    // V'_ij = sum_{l in D(j)} P_il A_jl^T; C += A_ii V'_ij + sum_{k in D(i)} A_ik V_kj.
    Matrix W = Matrix::Zero(mi, mj);
    for (const auto& [l, Ajl] : off_[j])
      if (nz_[Sym(i, l)])
        W.noalias() += Pp->block(Start(i), Start(l), mi, Size(l)) * Ajl.transpose();
    C.noalias() += diag_[i].A * W;
    for (const auto& [k, Aik] : off_[i])
      if (vnz_[Idx(k, j)]) C.noalias() += Aik * Vp->block(Start(k), Start(j), Size(k), mj);
    if (i == j) C = (0.5 * (C + C.transpose())).eval();
    SolveKernel(i, j, &C);
    W.noalias() += C * diag_[j].A.transpose();
    Vp->block(Start(i), Start(j), mi, mj) = W;
    Pp->block(Start(i), Start(j), mi, mj) = C;
    if (i != j) Pp->block(Start(j), Start(i), mj, mi) = C.transpose();
    return;
  }
  SolveKernel(i, j, &C);
  Pp->block(Start(i), Start(j), mi, mj) = C;
  if (i != j) Pp->block(Start(j), Start(i), mj, mi) = C.transpose();
}

// V_kj = sum_{l in D+(j)} P_kl A_jl^T for k > j (discrete only).
void BlockCore::SolveV(int k, int j, const Matrix* Pp, Matrix* Vp) const {
  const int mk = Size(k), mj = Size(j);
  Matrix W = Matrix::Zero(mk, mj);
  if (nz_[Sym(k, j)])
    W.noalias() += Pp->block(Start(k), Start(j), mk, mj) * diag_[j].A.transpose();
  for (const auto& [l, Ajl] : off_[j])
    if (nz_[Sym(k, l)])
      W.noalias() += Pp->block(Start(k), Start(l), mk, Size(l)) * Ajl.transpose();
  Vp->block(Start(k), Start(j), mk, mj) = W;
}

bool BlockCore::Solve(Mode mode, const Matrix& Q, Matrix* Pp, std::string* error) {
  const int n = s_.n;
  const std::size_t KK = static_cast<std::size_t>(K_) * K_;
  // Block pattern of Q (upper pairs).
  std::vector<char> qnz(KK, 0);
  for (int c = 0; c < n; ++c) {
    const int bc = s_.block_of_state[c];
    const double* col = Q.data() + static_cast<std::size_t>(c) * n;
    for (int r = 0; r < n; ++r)
      if (col[r] != 0.0) qnz[Sym(s_.block_of_state[r], bc)] = 1;
  }
  nz_.assign(KK, 0);
  det_.assign(KK, 0);
  level_.assign(KK, -1);
  const bool discrete = !Continuous();
  if (discrete) {
    vnz_.assign(KK, 0);
    vdet_.assign(KK, 0);
    vlevel_.assign(KK, -1);
  }
  // Aggregate of dependencies: all determined? any nonzero? highest level of the nonzero ones.
  struct Agg {
    bool det = true, nz = false;
    int level = -1;
    void AddP(char d, char z, int lev) {
      det = det && d;
      if (z) nz = true, level = std::max(level, lev);
    }
  };
  int max_level = -1;
  // Fast path of the continuous full solve: A_ik != 0 lookup and nonzero partners per block.
  std::vector<char> coupled;
  std::vector<std::vector<int>> nz_partners(K_);
  if (!discrete && mode == Mode::kFull) {
    coupled.assign(KK, 0);
    for (int i = 0; i < K_; ++i)
      for (const auto& [k, unused] : off_[i]) coupled[Idx(i, k)] = 1;
  }
  for (int j = K_ - 1; j >= 0; --j) {
    if (discrete) {
      // V_kj for k > j: its P blocks (k, l), l in D+(j), lie in columns > j or are (j, k).
      for (int k = K_ - 1; k > j; --k) {
        Agg g;
        std::size_t s = Sym(k, j);
        g.AddP(det_[s], nz_[s], level_[s]);
        for (const auto& [l, unused] : off_[j]) {
          s = Sym(k, l);
          g.AddP(det_[s], nz_[s], level_[s]);
        }
        vdet_[Idx(k, j)] = g.det;
        vnz_[Idx(k, j)] = g.nz && g.det;
        vlevel_[Idx(k, j)] = g.level;
      }
    }
    for (int i = j; i >= 0; --i) {
      Agg g;
      if (!discrete && mode == Mode::kFull) {
        // Every block is determined: only the nonzero dependencies matter. Walk the shorter
        // of "blocks coupled to i" and "known nonzero partners of j" (a navigation block
        // coupled to hundreds of sensors meets a column with two nonzeros).
        if (off_[i].size() <= nz_partners[j].size()) {
          for (const auto& [k, unused] : off_[i]) {
            const std::size_t s = Sym(k, j);
            if (nz_[s]) g.AddP(1, 1, level_[s]);
          }
        } else {
          for (int k : nz_partners[j])
            if (k > i && coupled[Idx(i, k)]) g.AddP(1, 1, level_[Sym(k, j)]);
        }
        if (i != j) {
          if (off_[j].size() <= nz_partners[i].size()) {
            for (const auto& [l, unused] : off_[j]) {
              const std::size_t s = Sym(i, l);
              if (nz_[s]) g.AddP(1, 1, level_[s]);
            }
          } else {
            for (int l : nz_partners[i])
              if (l > j && coupled[Idx(j, l)]) g.AddP(1, 1, level_[Sym(i, l)]);
          }
        }
      } else if (!discrete) {
        for (const auto& [k, unused] : off_[i]) {
          const std::size_t s = Sym(k, j);
          g.AddP(det_[s], nz_[s], level_[s]);
        }
        if (i != j)
          for (const auto& [l, unused] : off_[j]) {
            const std::size_t s = Sym(i, l);
            g.AddP(det_[s], nz_[s], level_[s]);
          }
      } else {
        for (const auto& [l, unused] : off_[j]) {  // V'_ij
          const std::size_t s = Sym(i, l);
          g.AddP(det_[s], nz_[s], level_[s]);
        }
      }
      Agg vprime = g;
      if (discrete)
        for (const auto& [k, unused] : off_[i]) {
          const std::size_t v = Idx(k, j);
          g.det = g.det && vdet_[v];
          if (vnz_[v]) g.nz = true, g.level = std::max(g.level, vlevel_[v]);
        }
      const std::size_t u = Sym(i, j);
      const bool pair_ok = mode == Mode::kFull || PairStable(i, j);
      det_[u] = pair_ok && g.det;
      nz_[u] = det_[u] && (qnz[u] || g.nz);
      level_[u] = nz_[u] ? g.level + 1 : -1;
      if (nz_[u]) {
        nz_partners[j].push_back(i);
        if (i != j) nz_partners[i].push_back(j);
      }
      max_level = std::max(max_level, level_[u]);
      if (discrete) {
        const std::size_t v = Idx(i, j);
        vdet_[v] = vprime.det && det_[u];
        vnz_[v] = vdet_[v] && (vprime.nz || nz_[u]);
        vlevel_[v] = std::max(vprime.level, level_[u]);
      }
    }
  }
  // Undetermined blocks count as "nonzero" for nobody: their dependents are undetermined.
  // Tasks per level.
  std::vector<std::vector<std::pair<int, int>>> ptasks(max_level + 1), vtasks(max_level + 1);
  for (int j = 0; j < K_; ++j)
    for (int i = 0; i <= j; ++i)
      if (nz_[Sym(i, j)]) ptasks[level_[Sym(i, j)]].emplace_back(i, j);
  if (discrete)
    for (int j = 0; j < K_; ++j)
      for (int k = j + 1; k < K_; ++k)
        if (vnz_[Idx(k, j)]) vtasks[vlevel_[Idx(k, j)]].emplace_back(k, j);

  if (mode == Mode::kFull) {
    Pp->setZero(n, n);
  } else {
    Pp->setConstant(n, n, std::numeric_limits<double>::quiet_NaN());
    for (int j = 0; j < K_; ++j)
      for (int i = 0; i <= j; ++i)
        if (det_[Sym(i, j)] && !nz_[Sym(i, j)]) {
          Pp->block(Start(i), Start(j), Size(i), Size(j)).setZero();
          Pp->block(Start(j), Start(i), Size(j), Size(i)).setZero();
        }
  }
  Matrix Vp;
  if (discrete) Vp.setZero(n, n);
  for (int L = 0; L <= max_level; ++L) {
    const auto& pt = ptasks[L];
    ParallelFor(pt.size(), [&](std::size_t t) {
      SolvePair(pt[t].first, pt[t].second, Q, Pp, &Vp);
    });
    const auto& vt = vtasks[L];
    ParallelFor(vt.size(), [&](std::size_t t) { SolveV(vt[t].first, vt[t].second, Pp, &Vp); });
  }
  // Non-finite check on the determined blocks only (NaN marks the undetermined ones).
  for (int j = 0; j < K_; ++j)
    for (int i = 0; i <= j; ++i)
      if (nz_[Sym(i, j)] && !Pp->block(Start(i), Start(j), Size(i), Size(j)).allFinite()) {
        *error = "non-finite entries in block (" + std::to_string(i) + ", " +
                 std::to_string(j) + ") of P (overflow: the equation is nearly singular)";
        return false;
      }
  return true;
}

// P (original order) from the permuted Pp.
void Unpermute(const BlockStructure& s, const Matrix& Pp, Matrix* P) {
  const int n = s.n;
  P->resize(n, n);
  for (int c = 0; c < n; ++c) {
    const int oc = s.permutation[c];
    for (int r = 0; r < n; ++r) (*P)(s.permutation[r], oc) = Pp(r, c);
  }
}

Eigen::SparseMatrix<double> SparseOf(const Matrix& A, const Pattern& pat) {
  const Index n = A.rows();
  Eigen::SparseMatrix<double> S(n, n);
  S.reserve(static_cast<Index>(pat.row.size()));
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(pat.row.size());
  for (Index c = 0; c < n; ++c)
    for (int q = pat.col_start[c]; q < pat.col_start[c + 1]; ++q)
      t.emplace_back(pat.row[q], c, A(pat.row[q], c));
  S.setFromTriplets(t.begin(), t.end());
  return S;
}

// Relative residual (CONTRACTS.md norms) with a sparse A; mask (optional) restricts the
// residual, P and Q to the determined entries and A to the states they involve.
double SparseResidual(EquationKind kind, const Matrix& A, const Pattern& pat, const Matrix& Q,
                      const Matrix& P,
                      const Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic>* mask) {
  const Index n = A.rows();
  if (n == 0) return 0.0;
  const Eigen::SparseMatrix<double> S = SparseOf(A, pat);
  const Matrix W = S * P;  // A P
  Matrix R = Q;
  double na = S.norm();
  if (kind == EquationKind::kContinuous) {
    R += W;
    R += W.transpose();
  } else {
    R.noalias() += (S * W.transpose()).transpose();  // A P A^T = (A (A P)^T)^T
    R -= P;
  }
  double nr, np, nq;
  if (mask) {
    std::vector<char> involved(n, 0);
    for (Index c = 0; c < n; ++c)
      for (Index r = 0; r < n; ++r)
        if ((*mask)(r, c)) involved[r] = involved[c] = 1;
    double a2 = 0;
    for (Index c = 0; c < n; ++c)
      for (int q = pat.col_start[c]; q < pat.col_start[c + 1]; ++q)
        if (involved[c] && involved[pat.row[q]]) a2 += A(pat.row[q], c) * A(pat.row[q], c);
    na = std::sqrt(a2);
    const auto m = mask->cast<double>();
    nr = (R.array() * m).matrix().norm();
    np = (P.array() * m).matrix().norm();
    nq = (Q.array() * m).matrix().norm();
  } else {
    nr = R.norm();
    np = P.norm();
    nq = Q.norm();
  }
  const double denom =
      kind == EquationKind::kContinuous ? 2.0 * na * np + nq : na * na * np + np + nq;
  return denom > 0 ? nr / denom : nr;
}

void CheckInputs(const Matrix& A, const Matrix& Q) {
  if (A.rows() != A.cols())
    throw std::invalid_argument("A must be square (it is " + std::to_string(A.rows()) + " x " +
                                std::to_string(A.cols()) + ")");
  if (Q.rows() != A.rows() || Q.cols() != A.cols())
    throw std::invalid_argument("Q must be " + std::to_string(A.rows()) + " x " +
                                std::to_string(A.rows()) + " (it is " + SizeText(Q) + ")");
  RequireFinite(A, "A");
  RequireFinite(Q, "Q");
}

BlockTriangularOptions Checked(const BlockTriangularOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("BlockTriangularOptions: " + error);
  return options;
}

}  // namespace

LyapunovSummary SolveLyapunovBlockTriangular(EquationKind kind, const Matrix& A,
                                             const Matrix& Q, Matrix* P,
                                             const BlockTriangularOptions& options_in,
                                             const BlockStructure* structure) {
  const auto start = Clock::now();
  const BlockTriangularOptions options = Checked(options_in);
  CheckInputs(A, Q);
  const bool continuous = kind == EquationKind::kContinuous;
  LyapunovSummary sum;
  sum.kind = kind;
  sum.method = LyapunovMethod::kBlockTriangular;
  sum.n = static_cast<int>(A.rows());
  sum.generalized = false;
  auto finish = [&](SolveStatus st, const std::string& msg) {
    sum.status = st;
    sum.message = msg;
    if (st != SolveStatus::kSuccess) sum.is_covariance = false;
    sum.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    return sum;
  };
  sum.symmetric_q = IsExactlySymmetric(Q);
  if (!sum.symmetric_q)
    return finish(SolveStatus::kNotApplicable,
                  "the block-triangular method needs a symmetric Q");
  BlockCore core(kind, options, A);
  std::string error;
  if (!core.Analyze(structure, &error)) return finish(SolveStatus::kNumericalFailure, error);
  sum.eigenvalues = core.eigenvalues();
  const Index n = A.rows();
  const auto& lambda = sum.eigenvalues;
  bool stable = true;
  double worst = continuous ? -std::numeric_limits<double>::infinity() : 0.0;
  for (Index i = 0; i < n; ++i) {
    const double v = continuous ? lambda(i).real() : std::abs(lambda(i));
    worst = std::max(worst, v);
    if (continuous ? !(v < 0.0) : !(v < 1.0)) stable = false;
  }
  sum.stable = stable;
  // Uniqueness on every eigenvalue pair, exactly the dense solver's test (a structurally zero
  // block of P with a singular pair would make the solution non-unique too).
  const double tau = options.singularity_tolerance > 0
                         ? options.singularity_tolerance
                         : 64.0 * std::max<Index>(n, 1) * std::numeric_limits<double>::epsilon();
  Vector abs_l = lambda.cwiseAbs(), re_l = lambda.real();
  std::size_t found = 0;
  // O(n) proof that no pair is singular for clearly stable spectra: continuous, every
  // |Re l_i| > tau |l_i| with Re l_i < 0 gives |Re l_i + Re l_j| > tau max(|l_i|, |l_j|);
  // discrete, max |l|^2 < 1 - tau gives |1 - l_i l_j| > tau.
  bool all_regular = n > 0;
  if (continuous) {
    for (Index i = 0; i < n && all_regular; ++i)
      all_regular = re_l(i) < 0.0 && -re_l(i) > tau * abs_l(i);
  } else {
    const double m = n ? abs_l.maxCoeff() : 0.0;
    all_regular = m * m < 1.0 - tau;
  }
  for (Index i = 0; i < n && !all_regular; ++i)
    for (Index j = i; j < n; ++j) {
      if (continuous) {
        if (std::abs(re_l(i) + re_l(j)) > tau * std::max(abs_l(i), abs_l(j))) continue;
      } else {
        const double prod = abs_l(i) * abs_l(j);
        if (std::abs(1.0 - prod) > tau * std::max(1.0, prod)) continue;
      }
      const std::complex<double> a = lambda(i), b = lambda(j);
      const bool singular =
          continuous ? std::abs(a + b) <= tau * std::max(std::abs(a), std::abs(b))
                     : std::abs(1.0 - a * b) <= tau * std::max(1.0, std::abs(a * b));
      if (singular) {
        ++found;
        if (sum.offending_eigenvalues.size() < 8) sum.offending_eigenvalues.emplace_back(a, b);
      }
    }
  if (found > 0) {
    const auto& [a, b] = sum.offending_eigenvalues.front();
    std::string msg = "eigenvalues " + ComplexString(a) + " and " + ComplexString(b) +
                      (continuous ? " give l_i + l_j = 0" : " give l_i l_j = 1");
    if (found > 1) msg += " (" + std::to_string(found) + " such pairs)";
    return finish(SolveStatus::kNoUniqueSolution, msg);
  }
  if (!stable)
    sum.warnings.push_back(
        std::string(continuous ? "F is not stable (max Re(l) = " : "A is not stable (max |l| = ") +
        Num(worst, 6) + "): P solves the equation but is not a steady-state covariance");
  Matrix Pp;
  if (!core.Solve(Mode::kFull, Q, &Pp, &error))
    return finish(SolveStatus::kNumericalFailure, error);
  Unpermute(core.structure(), Pp, P);
  sum.relative_residual = options.compute_residual
                              ? SparseResidual(kind, A, core.pattern(), Q, *P, nullptr)
                              : std::numeric_limits<double>::quiet_NaN();
  // Covariance: stable and Q PSD (a rounding-level shifted Cholesky, as the dense solver).
  bool q_psd = true;
  if (stable && n > 0) {
    q_psd = IsPositiveSemidefiniteByComponents(Q);
    if (!q_psd) sum.warnings.push_back("Q is not positive semidefinite: P is not a covariance");
  }
  sum.is_covariance = stable && q_psd;
  return finish(SolveStatus::kSuccess, "");
}

PartialSteadyStateResult PartialSteadyState(EquationKind kind, const Matrix& A, const Matrix& Q,
                                            const BlockTriangularOptions& options_in) {
  const BlockTriangularOptions options = Checked(options_in);
  CheckInputs(A, Q);
  PartialSteadyStateResult res;
  const int n = static_cast<int>(A.rows());
  if (!IsExactlySymmetric(Q)) {
    res.status = SolveStatus::kNotApplicable;
    res.message = "the partial steady state needs a symmetric Q";
    return res;
  }
  BlockCore core(kind, options, A);
  std::string error;
  if (!core.Analyze(nullptr, &error)) {
    res.status = SolveStatus::kNumericalFailure;
    res.message = error;
    return res;
  }
  res.structure = core.structure();
  res.eigenvalues = core.eigenvalues();
  Matrix Pp;
  if (!core.Solve(Mode::kPartial, Q, &Pp, &error)) {
    res.status = SolveStatus::kNumericalFailure;
    res.message = error;
    return res;
  }
  const BlockStructure& s = res.structure;
  Unpermute(s, Pp, &res.P);
  res.determined.resize(n, n);
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < n; ++r)
      res.determined(r, c) = core.Determined(s.block_of_state[r], s.block_of_state[c]);
  for (int st = 0; st < n; ++st) {
    const int b = s.block_of_state[st];
    (core.Determined(b, b) ? res.steady_states : res.unsteady_states).push_back(st);
  }
  const Index ns = static_cast<Index>(res.steady_states.size());
  res.P_steady.resize(ns, ns);
  for (Index c = 0; c < ns; ++c)
    for (Index r = 0; r < ns; ++r)
      res.P_steady(r, c) = res.P(res.steady_states[r], res.steady_states[c]);
  if (options.compute_residual) {
    const Matrix P0 = res.determined.select(res.P.array(), 0.0).matrix();
    res.relative_residual = SparseResidual(kind, A, core.pattern(), Q, P0, &res.determined);
  } else {
    res.relative_residual = std::numeric_limits<double>::quiet_NaN();
  }
  if (!res.unsteady_states.empty())
    res.warnings.push_back(std::to_string(res.unsteady_states.size()) + " of " +
                           std::to_string(n) + " states have no steady state");
  res.status = SolveStatus::kSuccess;
  return res;
}

}  // namespace covprop
