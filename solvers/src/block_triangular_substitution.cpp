// The block back-substitution: blocks of A, the partial steady state's undetermined pairs,
// the structural closure and the numeric push-form solve. docs/block-triangular.md.
#include "covprop/solvers/internal/block_triangular_substitution.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include "covprop/core/error.hpp"
#include "covprop/solvers/internal/block_triangular_kernels.hpp"
#include "covprop/solvers/internal/schur.hpp"
#include "covprop/core/internal/symmetric.hpp"

namespace covprop::internal {

namespace {

// Open-addressing set of block pairs (i, j), i <= j, mapping each to its insertion index.
class PairSet {
 public:
  explicit PairSet(std::size_t expected) {
    std::size_t cap = 16;
    while (cap < 2 * expected) cap *= 2;
    SetCapacity(cap);
  }
  // Index of the pair; inserted (and *inserted = true) if new.
  int Insert(int i, int j, bool* inserted) {
    if (2 * (size_ + 1) > keys_.size()) Grow();
    const std::uint64_t key = Key(i, j);
    std::size_t h = Hash(key);
    while (keys_[h] != kEmpty) {
      if (keys_[h] == key) {
        *inserted = false;
        return index_[h];
      }
      h = (h + 1) & (keys_.size() - 1);
    }
    keys_[h] = key;
    index_[h] = static_cast<int>(size_);
    *inserted = true;
    return static_cast<int>(size_++);
  }

 private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  static std::uint64_t Key(int i, int j) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(i)) << 32) |
           static_cast<std::uint32_t>(j);
  }
  // Fibonacci hashing: the top bits of the product depend on both halves of the key.
  std::size_t Hash(std::uint64_t key) const {
    return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_);
  }
  void SetCapacity(std::size_t cap) {
    keys_.assign(cap, kEmpty);
    index_.resize(cap);
    shift_ = 64;
    while ((std::size_t{1} << (64 - shift_)) < cap) --shift_;
  }
  void Grow() {
    std::vector<std::uint64_t> old_keys;
    std::vector<int> old_index;
    old_keys.swap(keys_);
    old_index.swap(index_);
    SetCapacity(2 * old_keys.size());
    for (std::size_t t = 0; t < old_keys.size(); ++t) {
      if (old_keys[t] == kEmpty) continue;
      std::size_t h = Hash(old_keys[t]);
      while (keys_[h] != kEmpty) h = (h + 1) & (keys_.size() - 1);
      keys_[h] = old_keys[t];
      index_[h] = old_index[t];
    }
  }
  std::vector<std::uint64_t> keys_;
  std::vector<int> index_;
  std::size_t size_ = 0;
  int shift_ = 64;
};

}  // namespace

bool BlockBackSubstitution::Analyze(std::string* error) {
  const int n = s_.n;
  const std::vector<int>& a_start = a_nz_.pattern.col_start;
  const std::vector<int>& a_row = a_nz_.pattern.row;
  pos_.resize(n);
  for (int p = 0; p < n; ++p) pos_[s_.permutation[p]] = p;
  diag_offset_.resize(K_ + 1);
  diag_offset_[0] = 0;
  for (int b = 0; b < K_; ++b)
    diag_offset_[b + 1] = diag_offset_[b] + static_cast<std::size_t>(Size(b)) * Size(b);
  diag_A_.assign(diag_offset_[K_], 0.0);
  // Off-diagonal entries bucketed by row block (counting sort); columns are visited in the
  // permuted order, so every bucket comes out sorted by column block.
  std::vector<int> row_count(K_ + 1, 0);
  for (int c = 0; c < n; ++c) {
    const int bc = s_.block_of_state[c];
    for (int q = a_start[c]; q < a_start[c + 1]; ++q) {
      const int br = s_.block_of_state[a_row[q]];
      if (br == bc) {
        diag_A_[diag_offset_[br] + (pos_[c] - Start(bc)) * static_cast<std::size_t>(Size(br)) +
                (pos_[a_row[q]] - Start(br))] = a_nz_.val[q];
      } else if (br > bc) {
        throw InputError(
            "block structure does not belong to A (A is not block upper triangular in it)");
      } else {
        ++row_count[br + 1];
      }
    }
  }
  for (int b = 0; b < K_; ++b) row_count[b + 1] += row_count[b];
  const int n_off = row_count[K_];
  std::vector<int> fill(row_count.begin(), row_count.end() - 1);
  std::vector<int> off_col(n_off);  // permuted column position
  std::vector<int> off_row(n_off);  // permuted row position
  std::vector<double> off_val(n_off);
  for (int pc = 0; pc < n; ++pc) {
    const int c = s_.permutation[pc], bc = s_.block_of_state[c];
    for (int q = a_start[c]; q < a_start[c + 1]; ++q) {
      const int br = s_.block_of_state[a_row[q]];
      if (br == bc) continue;
      const int t = fill[br]++;
      off_col[t] = pc;
      off_row[t] = pos_[a_row[q]];
      off_val[t] = a_nz_.val[q];
    }
  }
  couple_start_.assign(K_ + 1, 0);
  couple_block_.clear();
  couple_offset_.clear();
  std::size_t total = 0;
  std::vector<int> block_of_pos(n);
  for (int b = 0; b < K_; ++b)
    for (int p = Start(b); p < Start(b + 1); ++p) block_of_pos[p] = b;
  for (int i = 0; i < K_; ++i) {
    for (int t = row_count[i]; t < row_count[i + 1]; ++t) {
      const int k = block_of_pos[off_col[t]];
      if (couple_block_.size() > static_cast<std::size_t>(couple_start_[i]) &&
          couple_block_.back() == k)
        continue;
      couple_block_.push_back(k);
      couple_offset_.push_back(total);
      total += static_cast<std::size_t>(Size(i)) * Size(k);
    }
    couple_start_[i + 1] = static_cast<int>(couple_block_.size());
  }
  couple_A_.assign(total, 0.0);
  for (int i = 0; i < K_; ++i) {
    int e = couple_start_[i];
    for (int t = row_count[i]; t < row_count[i + 1]; ++t) {
      const int k = block_of_pos[off_col[t]];
      while (couple_block_[e] != k) ++e;
      couple_A_[couple_offset_[e] + (off_col[t] - Start(k)) * static_cast<std::size_t>(Size(i)) +
                (off_row[t] - Start(i))] = off_val[t];
    }
  }
  // Reverse coupling U(k).
  driven_start_.assign(K_ + 1, 0);
  for (int k : couple_block_) ++driven_start_[k + 1];
  for (int b = 0; b < K_; ++b) driven_start_[b + 1] += driven_start_[b];
  driven_block_.resize(couple_block_.size());
  driven_entry_.resize(couple_block_.size());
  std::vector<int> dfill(driven_start_.begin(), driven_start_.end() - 1);
  for (int i = 0; i < K_; ++i)
    for (int e = couple_start_[i]; e < couple_start_[i + 1]; ++e) {
      driven_entry_[dfill[couple_block_[e]]] = e;
      driven_block_[dfill[couple_block_[e]]++] = i;
    }
  // Schur forms (blocks of size >= 2) and eigenvalues.
  diag_T_ = diag_A_;
  diag_U_.assign(diag_offset_[K_], 0.0);
  eigenvalues_.resize(n);
  Matrix D;
  RealSchurForm schur;
  for (int b = 0; b < K_; ++b) {
    const int m = Size(b);
    const double* a = diag_A_.data() + diag_offset_[b];
    if (m == 1) {
      eigenvalues_(Start(b)) = a[0];
      diag_U_[diag_offset_[b]] = 1.0;
      continue;
    }
    D = Eigen::Map<const Matrix>(a, m, m);
    std::string why;
    if (!ComputeRealSchur(D, &schur, &why, true)) {
      *error = "Schur decomposition of diagonal block " + std::to_string(b) + " failed: " + why;
      return false;
    }
    Eigen::Map<Matrix>(diag_T_.data() + diag_offset_[b], m, m) = schur.T;
    Eigen::Map<Matrix>(diag_U_.data() + diag_offset_[b], m, m) = schur.U;
    eigenvalues_.segment(Start(b), m) = schur.eigenvalues;
  }
  return true;
}

void BlockBackSubstitution::MarkUndetermined(double tau) {
  const bool cont = Continuous();
  // Per block: largest real part and modulus of its eigenvalues (the pair test's bounds).
  std::vector<double> max_re(K_), max_abs(K_);
  for (int b = 0; b < K_; ++b) {
    const auto eig = eigenvalues_.segment(Start(b), Size(b));
    max_re[b] = eig.real().maxCoeff();
    max_abs[b] = eig.cwiseAbs().maxCoeff();
  }
  const std::size_t K = static_cast<std::size_t>(K_);
  undetermined_.assign(K * K, 0);
  std::vector<std::pair<int, int>> work;
  auto mark = [&](int a, int b) {
    if (undetermined_[a * K + b]) return;
    undetermined_[a * K + b] = undetermined_[b * K + a] = 1;
    work.emplace_back(a, b);
  };
  // Seeds: the pairs whose operator is not stable (rule 1).
  for (int j = 0; j < K_; ++j)
    for (int i = 0; i <= j; ++i) {
      const bool stable =
          cont ? max_re[i] + max_re[j] < -tau * std::max(max_abs[i], max_abs[j])
               : max_abs[i] * max_abs[j] < 1.0 - tau * std::max(1.0, max_abs[i] * max_abs[j]);
      if (!stable) mark(i, j);
    }
  // Rule 2: P_kl enters the forcing of P_il for i in U(k) and of P_kj for j in U(l) (the
  // discrete A_ik P_kl A_jl^T reaches (i, j) through (i, l)), so undetermined spreads as
  // "nonzero" does in Closure.
  while (!work.empty()) {
    const auto [k, l] = work.back();
    work.pop_back();
    for (int e = driven_start_[k]; e < driven_start_[k + 1]; ++e) mark(driven_block_[e], l);
    for (int e = driven_start_[l]; e < driven_start_[l + 1]; ++e) mark(k, driven_block_[e]);
  }
}

// Structurally nonzero pairs: Q's nonzero blocks, closed under
// P_kl != 0  =>  P_il != 0 for i in U(k), and P_kj != 0 for j in U(l)
// (the continuous forcing; the discrete forcing A_ik P_kl A_jl^T reaches the same closure
// through (i, l)). Generically (no exact cancellation) these are the nonzero blocks of P.
// Undetermined pairs are left out: everything they reach is undetermined too.
void BlockBackSubstitution::Closure(const Nonzeros& q_nz) {
  const int n = s_.n;
  PairSet set(static_cast<std::size_t>(q_nz.pattern.row.size()) + 2 * K_);
  pair_i_.clear();
  pair_j_.clear();
  const bool partial = !undetermined_.empty();
  auto add = [&](int a, int b) {
    if (a > b) std::swap(a, b);
    if (partial && undetermined_[static_cast<std::size_t>(a) * K_ + b]) return;
    bool inserted;
    set.Insert(a, b, &inserted);
    if (inserted) pair_i_.push_back(a), pair_j_.push_back(b);
  };
  for (int c = 0; c < n; ++c) {
    const int bc = s_.block_of_state[c];
    for (int q = q_nz.pattern.col_start[c]; q < q_nz.pattern.col_start[c + 1]; ++q) {
      const int br = s_.block_of_state[q_nz.pattern.row[q]];
      if (br <= bc) add(br, bc);  // the mirrored entry adds the other half
    }
  }
  for (std::size_t t = 0; t < pair_i_.size(); ++t) {  // work list: pair_i_ grows
    const int k = pair_i_[t], l = pair_j_[t];
    for (int e = driven_start_[k]; e < driven_start_[k + 1]; ++e) add(driven_block_[e], l);
    for (int e = driven_start_[l]; e < driven_start_[l + 1]; ++e) add(k, driven_block_[e]);
  }
}

void BlockBackSubstitution::SolvePair(int i, int j, double* C, double* work) const {
  SolveBlockPair(Continuous(), i == j, Size(i), diag_T_.data() + diag_offset_[i],
                 diag_U_.data() + diag_offset_[i], Size(j), diag_T_.data() + diag_offset_[j],
                 diag_U_.data() + diag_offset_[j], C, work);
}

bool BlockBackSubstitution::Solve(const Eigen::Ref<const Matrix>& Q, const Nonzeros& q_nz, Matrix* P,
                                  std::string* error) {
  const int n = s_.n;
  // 1. Structurally nonzero (determined) pairs.
  Closure(q_nz);
  const int np = static_cast<int>(pair_i_.size());
  // 2. Pairs by column j (ascending i): counting sort on j, then on i within the column.
  std::vector<int> col_start(K_ + 1, 0), by_col(np);
  for (int p = 0; p < np; ++p) ++col_start[pair_j_[p] + 1];
  for (int b = 0; b < K_; ++b) col_start[b + 1] += col_start[b];
  {
    std::vector<int> fill(col_start.begin(), col_start.end() - 1);
    for (int p = 0; p < np; ++p) by_col[fill[pair_j_[p]]++] = p;
    for (int j = 0; j < K_; ++j)
      std::sort(by_col.begin() + col_start[j], by_col.begin() + col_start[j + 1],
                [&](int a, int b) { return pair_i_[a] < pair_i_[b]; });
  }
  pair_offset_.resize(np);
  std::size_t total = 0;
  for (int t = 0; t < np; ++t) {
    const int p = by_col[t];
    pair_offset_[p] = total;
    total += static_cast<std::size_t>(Size(pair_i_[p])) * Size(pair_j_[p]);
  }
  values_.assign(total, 0.0);
  // partners(b): i of the pairs (i, b) and j of the pairs (b, j); filling column by column in
  // ascending order leaves every list sorted.
  partner_start_.assign(K_ + 1, 0);
  for (int p = 0; p < np; ++p) {
    ++partner_start_[pair_j_[p] + 1];
    if (pair_i_[p] != pair_j_[p]) ++partner_start_[pair_i_[p] + 1];
  }
  for (int b = 0; b < K_; ++b) partner_start_[b + 1] += partner_start_[b];
  const int ne = partner_start_[K_];
  partner_block_.resize(ne);
  partner_pair_.resize(ne);
  {
    std::vector<int> fill(partner_start_.begin(), partner_start_.end() - 1);
    pair_entry_ij_.resize(np);
    pair_entry_ji_.resize(np);
    for (int t = 0; t < np; ++t) {
      const int p = by_col[t], i = pair_i_[p], j = pair_j_[p];
      pair_entry_ij_[p] = fill[j];
      partner_block_[fill[j]] = i;
      partner_pair_[fill[j]++] = p;
      pair_entry_ji_[p] = i == j ? pair_entry_ij_[p] : fill[i];
      if (i != j) {
        partner_block_[fill[i]] = j;
        partner_pair_[fill[i]++] = p;
      }
    }
  }
  const bool cont = Continuous();
  // V storage, one block V_kj (m_k x m_j) per entry (k in partners(j)).
  v_offset_.resize(ne);
  std::size_t vt = 0;
  for (int l = 0; l < K_; ++l)
    for (int e = partner_start_[l]; e < partner_start_[l + 1]; ++e) {
      v_offset_[e] = vt;
      vt += static_cast<std::size_t>(Size(partner_block_[e])) * Size(l);
    }
  v_values_.assign(vt, 0.0);
  // 3. Numeric back-substitution, columns j from the last, rows i from j up, in "push" form:
  //    every block, once final, adds its products to the forcing of the blocks it drives, so
  //    each nonzero product is formed once and no pair is ever searched for. Per column j:
  //      V'_kj = sum_{l in D(j)} P_kl A_jl^T for the partners k of j (P_kl, l > j: final);
  //      continuous: C_ij = Q_ij + sum_{k in D(i)} A_ik P_kj + V'_ij (i < j),
  //                  C_jj = Q_jj + M + M^T, M = sum_{k in D(j)} A_jk P_kj;
  //      discrete:   V_kj = V'_kj + P_kj A_jj^T, C_ij = Q_ij + A_ii V'_ij + sum_k A_ik V_kj.
  //    The pushes come from k > j at the start of the column and from each P_ij (V_ij) as it
  //    is solved (i descending, so the receiving pairs i' < i come later). Every sum runs in a
  //    fixed order. In the partial steady state a product may target an undetermined pair,
  //    which is not stored (and not needed): those are skipped.
  const bool partial = !undetermined_.empty();
  std::vector<int> slot(K_, -1);  // entry of block k in partners(j), for the current column
  std::vector<int> slot_column(K_, -1);  // the column slot[k] belongs to
  auto stored = [&](int k, int j) { return !partial || slot_column[k] == j; };
  const int maxm = s_.MaxBlockSize();
  std::vector<double> work(2 * static_cast<std::size_t>(maxm) * maxm);
  auto push = [&](int k, int j, const View& X) {
    // C_ij += A_ik X for i in U(k), i <= j (X = P_kj or V_kj, m_k x m_j).
    const int mk = Size(k), mj = Size(j);
    for (int d = driven_start_[k]; d < driven_start_[k + 1]; ++d) {
      const int i = driven_block_[d];
      if (i > j) break;
      if (!stored(i, j)) continue;
      AddProduct(Size(i), mj, mk, 1.0, couple_A_.data() + couple_offset_[driven_entry_[d]],
                 Size(i), false, X.data, X.ld, X.t,
                 values_.data() + pair_offset_[partner_pair_[slot[i]]], Size(i));
    }
  };
  for (int j = K_ - 1; j >= 0; --j) {
    const int mj = Size(j), e0 = partner_start_[j], e1 = partner_start_[j + 1];
    const double* Ajj = diag_A_.data() + diag_offset_[j];
    for (int e = e0; e < e1; ++e) {
      slot[partner_block_[e]] = e;
      slot_column[partner_block_[e]] = j;
    }
    // Right-hand sides start as Q_ij (continuous diagonal: Q_jj / 2, see below).
    for (int t = col_start[j]; t < col_start[j + 1]; ++t) {
      const int p = by_col[t], i = pair_i_[p], mi = Size(i);
      double* C = values_.data() + pair_offset_[p];
      const double scale = cont && i == j ? 0.5 : 1.0;
      for (int c = 0; c < mj; ++c)
        for (int r = 0; r < mi; ++r)
          C[r + static_cast<std::size_t>(c) * mi] =
              scale * Q(s_.permutation[Start(i) + r], s_.permutation[Start(j) + c]);
    }
    // V'_kj (continuous: only k < j is used).
    for (int c = couple_start_[j]; c < couple_start_[j + 1]; ++c) {
      const int l = couple_block_[c], ml = Size(l);
      const double* Ajl = couple_A_.data() + couple_offset_[c];
      for (int e2 = partner_start_[l]; e2 < partner_start_[l + 1]; ++e2) {
        const int k = partner_block_[e2];
        if (cont && k >= j) break;
        if (!stored(k, j)) continue;
        const View Pkl = PView(e2, k);
        AddProduct(Size(k), mj, ml, 1.0, Pkl.data, Pkl.ld, Pkl.t, Ajl, mj, true,
                   v_values_.data() + v_offset_[slot[k]], Size(k));
      }
    }
    // Pushes of the partners k > j (their P_kj are final).
    for (int e = e1 - 1; e >= e0 && partner_block_[e] > j; --e) {
      const int k = partner_block_[e], mk = Size(k);
      const View Pkj = PView(e, k);
      if (cont) {
        push(k, j, Pkj);
      } else {
        double* V = v_values_.data() + v_offset_[e];
        AddProduct(mk, mj, mj, 1.0, Pkj.data, Pkj.ld, Pkj.t, Ajj, mj, true, V, mk);
        push(k, j, View{V, mk, false});
      }
    }
    for (int t = col_start[j + 1] - 1; t >= col_start[j]; --t) {
      const int p = by_col[t], i = pair_i_[p], mi = Size(i);
      const std::size_t mm = static_cast<std::size_t>(mi) * mj;
      double* C = values_.data() + pair_offset_[p];  // right-hand side, solved in place
      double* V = v_values_.data() + v_offset_[slot[i]];  // V'_ij
      if (cont) {
        if (i == j) {
          for (int c = 0; c < mj; ++c)  // (Q/2 + M) + (Q/2 + M)^T
            for (int r = c; r < mi; ++r) {
              const double v = C[r + c * mi] + C[c + r * mi];
              C[r + c * mi] = C[c + r * mi] = v;
            }
        } else {
          for (std::size_t q = 0; q < mm; ++q) C[q] += V[q];
        }
      } else {
        AddProduct(mi, mj, mi, 1.0, diag_A_.data() + diag_offset_[i], mi, false, V, mi, false,
                   C, mi);
        if (i == j) {
          Eigen::Map<Matrix> Cm(C, mi, mj);
          Symmetrize(&Cm);
        }
      }
      SolvePair(i, j, C, work.data());
      if (cont) {
        push(i, j, View{C, mi, false});
      } else {
        AddProduct(mi, mj, mj, 1.0, C, mi, false, Ajj, mj, true, V, mi);  // V_ij
        push(i, j, View{V, mi, false});
      }
    }
  }
  for (int p = 0; p < np; ++p) {
    const double* X = values_.data() + pair_offset_[p];
    const std::size_t mm = static_cast<std::size_t>(Size(pair_i_[p])) * Size(pair_j_[p]);
    for (std::size_t t = 0; t < mm; ++t)
      if (!std::isfinite(X[t])) {
        *error = "non-finite entries in block (" + std::to_string(pair_i_[p]) + ", " +
                 std::to_string(pair_j_[p]) +
                 ") of P (overflow: the equation is nearly singular)";
        return false;
      }
  }
  // 4. P in the original order: zeros, then the nonzero blocks and their mirror images.
  P->setZero(n, n);
  for (int p = 0; p < np; ++p) {
    const int i = pair_i_[p], j = pair_j_[p], mi = Size(i), mj = Size(j);
    const double* X = values_.data() + pair_offset_[p];
    const int* ri = s_.permutation.data() + Start(i);
    const int* cj = s_.permutation.data() + Start(j);
    for (int c = 0; c < mj; ++c)
      for (int r = 0; r < mi; ++r) {
        const double v = X[r + c * mi];
        (*P)(ri[r], cj[c]) = v;
        (*P)(cj[c], ri[r]) = v;
      }
  }
  return true;
}

}  // namespace covprop::internal
