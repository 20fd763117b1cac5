#include "covprop/solvers/block_propagation.hpp"
#include "covprop/core/error.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>

#include "covprop/core/cancel.hpp"
#include "covprop/core/internal/symmetric.hpp"
#include "covprop/core/internal/threads.hpp"
#include "covprop/core/internal/validation.hpp"
#include "covprop/solvers/internal/diagonal_tail_kernel.hpp"

namespace covprop {
namespace {

using CMap = Eigen::Map<const Matrix, 0, Eigen::OuterStride<>>;
using MMap = Eigen::Map<Matrix, 0, Eigen::OuterStride<>>;
using CMap3 = Eigen::Map<const Eigen::Matrix3d, 0, Eigen::OuterStride<>>;
using MMap3 = Eigen::Map<Eigen::Matrix3d, 0, Eigen::OuterStride<>>;

// Non-finite test on the bits: the exponent is all ones iff adding one exponent unit to the
// masked exponent carries into the sign bit.
constexpr std::uint64_t kExponentBits = 0x7ff0000000000000ULL;
constexpr std::uint64_t kExponentUnit = 0x0010000000000000ULL;

/// dst += op(A) op(B), with a fixed-size path for 3 x 3 x 3 (sensor triads), where Eigen's
/// dynamic path would pay call overhead for 27 multiply-adds.
void AddProduct(double* dst, Eigen::Index ldd, Eigen::Index m, Eigen::Index n, const double* a,
                Eigen::Index lda, bool ta, const double* b, Eigen::Index ldb, bool tb,
                Eigen::Index k) {
  if (m == 3 && n == 3 && k == 3) {
    MMap3 D(dst, Eigen::OuterStride<>(ldd));
    const CMap3 A(a, Eigen::OuterStride<>(lda));
    const CMap3 B(b, Eigen::OuterStride<>(ldb));
    if (!ta && !tb) D.noalias() += A * B;
    if (!ta && tb) D.noalias() += A * B.transpose();
    if (ta && !tb) D.noalias() += A.transpose() * B;
    if (ta && tb) D.noalias() += A.transpose() * B.transpose();
    return;
  }
  MMap D(dst, m, n, Eigen::OuterStride<>(ldd));
  const CMap A(a, ta ? k : m, ta ? m : k, Eigen::OuterStride<>(lda));
  const CMap B(b, tb ? n : k, tb ? k : n, Eigen::OuterStride<>(ldb));
  if (!ta && !tb) D.noalias() += A * B;
  if (!ta && tb) D.noalias() += A * B.transpose();
  if (ta && !tb) D.noalias() += A.transpose() * B;
  if (ta && tb) D.noalias() += A.transpose() * B.transpose();
}

BlockKind Classify(const Eigen::Ref<const Matrix>& b) {
  bool zero = true, offdiag_zero = b.rows() == b.cols(), ones = offdiag_zero;
  for (Eigen::Index j = 0; j < b.cols(); ++j)
    for (Eigen::Index i = 0; i < b.rows(); ++i) {
      const double v = b(i, j);
      if (v != 0.0) zero = false;
      if (i != j && v != 0.0) offdiag_zero = false;
      if (i == j && v != 1.0) ones = false;
    }
  if (zero) return BlockKind::kZero;
  if (offdiag_zero) return ones ? BlockKind::kIdentity : BlockKind::kDiagonal;
  return BlockKind::kDense;
}

}  // namespace

BlockPropagator::BlockPropagator(const BlockSparseMatrix& Phi, const BlockSparseMatrix& Qd,
                                 const BlockPropagatorOptions& options) {
  Prepare(Phi, Qd, options);
}

bool BlockPropagatorOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (max_block < 1) return fail("max_block must be >= 1, got " + std::to_string(max_block));
  if (!internal::ValidThreadCount(num_threads, error)) return false;
  if (parallel_min_dim < 0)
    return fail("parallel_min_dim must be >= 0, got " + std::to_string(parallel_min_dim));
  if (diagonal_tail_parallel_min_dim < 0)
    return fail("diagonal_tail_parallel_min_dim must be >= 0, got " +
                std::to_string(diagonal_tail_parallel_min_dim));
  if (!diagonal_tail_isa.empty()) {
    int count = 0;
    const internal::TailKernels* all = internal::AvailableTailKernels(&count);
    std::string names;
    bool found = false;
    for (int v = 0; v < count; ++v) {
      found = found || diagonal_tail_isa == all[v].name;
      names += std::string(v ? ", " : "") + all[v].name;
    }
    if (!found)
      return fail("diagonal_tail_isa '" + diagonal_tail_isa + "' is not one this CPU runs (" +
                  names + ")");
  }
  return true;
}

void BlockPropagator::Prepare(const BlockSparseMatrix& Phi, const BlockSparseMatrix& Qd,
                              const BlockPropagatorOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("BlockPropagatorOptions: " + why);
  if (Phi.symmetric())
    throw InputError("BlockPropagator: Phi must have general storage");
  if (Phi.partition() != Qd.partition())
    throw InputError("BlockPropagator: Phi is on partition " +
                                Phi.partition().ToString() + " but Qd on " +
                                Qd.partition().ToString());
  if (Phi.rows() == 0) throw InputError("BlockPropagator: Phi is empty (0 x 0)");
  if (!Phi.AllFinite()) throw InputError("Phi has a non-finite entry");
  if (!Qd.AllFinite()) throw InputError("Qd has a non-finite entry");
  n_ = 0;  // not prepared until the end (exception safety of prepared())
  options_ = options;
  user_part_ = Phi.partition();
  const Eigen::Index n = Phi.rows();

  // Refined partition: split large blocks evenly into pieces of at most max_block.
  std::vector<Eigen::Index> sizes;
  for (Eigen::Index s : user_part_.sizes()) {
    if (s == 0) continue;
    const Eigen::Index pieces = (s + options.max_block - 1) / options.max_block;
    for (Eigen::Index p = 0; p < pieces; ++p)
      sizes.push_back(s / pieces + (p < s % pieces ? 1 : 0));
  }
  part_ = BlockPartition(std::move(sizes));
  const Eigen::Index nb = part_.num_blocks();

  phi_dense_ = Phi.ToDense();
  qd_dense_ = Qd.ToDense();
  if (!Qd.symmetric()) {  // general storage: the upper triangle is the truth
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = j + 1; i < n; ++i) qd_dense_(i, j) = qd_dense_(j, i);
  }
  phi_diag_ = phi_dense_.diagonal();

  // Non-zero blocks of Phi (all) and Qd (upper), classified exactly on the refined partition.
  phi_.clear();
  qd_.clear();
  phi_row_.assign(static_cast<size_t>(nb) + 1, 0);
  qd_row_.assign(static_cast<size_t>(nb) + 1, 0);
  for (Eigen::Index i = 0; i < nb; ++i) {
    for (Eigen::Index j = 0; j < nb; ++j) {
      const auto make = [&](const Matrix& M) {
        KBlock b;
        b.row = i;
        b.col = j;
        b.kind = Classify(M.block(part_.offset(i), part_.offset(j), part_.size(i), part_.size(j)));
        b.ld = M.rows();
        if (b.kind == BlockKind::kDense) {
          b.data = M.data() + part_.offset(j) * M.rows() + part_.offset(i);
        } else {
          b.data = nullptr;  // identity or diagonal: the diagonal is read from the dense copy
        }
        return b;
      };
      KBlock p = make(phi_dense_);
      if (p.kind != BlockKind::kZero) phi_.push_back(p);
      if (j >= i) {
        KBlock q = make(qd_dense_);
        if (q.kind != BlockKind::kZero) qd_.push_back(q);
      }
    }
    phi_row_[static_cast<size_t>(i) + 1] = static_cast<Eigen::Index>(phi_.size());
    qd_row_[static_cast<size_t>(i) + 1] = static_cast<Eigen::Index>(qd_.size());
  }
  // Diagonal and identity blocks off the block diagonal need their own diagonal vector (the
  // dense copy holds it on the block's own diagonal): point data at the block's (0, 0) entry,
  // entry t is then data[t * (ld + 1)].
  for (KBlock& b : phi_)
    if (b.kind == BlockKind::kDiagonal)
      b.data = phi_dense_.data() + part_.offset(b.col) * n + part_.offset(b.row);
  for (KBlock& b : qd_)
    if (b.kind == BlockKind::kDiagonal)
      b.data = qd_dense_.data() + part_.offset(b.col) * n + part_.offset(b.row);

  // A "diagonal-only" block row has a single Phi block, on the block diagonal, identity or
  // diagonal (a sensor with its own scalar dynamics). For rows i and j both diagonal-only,
  // P+_ij = D_i P_ij D_j + Qd_ij elementwise: no W needed ("fused" output tasks).
  diag_only_.assign(static_cast<size_t>(nb), 0);
  for (Eigen::Index i = 0; i < nb; ++i) {
    const Eigen::Index first = phi_row_[static_cast<size_t>(i)];
    if (phi_row_[static_cast<size_t>(i) + 1] - first != 1) continue;
    const KBlock& b = phi_[static_cast<size_t>(first)];
    if (b.col == i && (b.kind == BlockKind::kIdentity || b.kind == BlockKind::kDiagonal))
      diag_only_[static_cast<size_t>(i)] = 1;
  }
  // Output tasks (i, j >= i); W_il is needed for l in row j of Phi for every non-fused (i, j).
  w_tasks_.clear();
  o_tasks_.clear();
  fused_.clear();
  std::vector<unsigned char> need(static_cast<size_t>(nb * nb), 0);
  for (Eigen::Index i = 0; i < nb; ++i)
    for (Eigen::Index j = i; j < nb; ++j) {
      o_tasks_.push_back({i, j});
      const bool fused = diag_only_[static_cast<size_t>(i)] && diag_only_[static_cast<size_t>(j)];
      fused_.push_back(fused ? 1 : 0);
      if (fused) continue;
      for (Eigen::Index t = phi_row_[static_cast<size_t>(j)];
           t < phi_row_[static_cast<size_t>(j) + 1]; ++t)
        need[static_cast<size_t>(i * nb + phi_[static_cast<size_t>(t)].col)] = 1;
    }
  for (Eigen::Index i = 0; i < nb; ++i) {
    if (phi_row_[static_cast<size_t>(i)] == phi_row_[static_cast<size_t>(i) + 1])
      continue;  // row i of Phi is zero: W_i. = 0 is never formed (w_nz_ stays 0)
    for (Eigen::Index l = 0; l < nb; ++l)
      if (need[static_cast<size_t>(i * nb + l)]) w_tasks_.push_back({i, l});
  }

  user_of_.resize(static_cast<size_t>(nb));
  for (Eigen::Index b = 0; b < nb; ++b)
    user_of_[static_cast<size_t>(b)] = user_part_.BlockOf(part_.offset(b));
  closed_pattern_.clear();
  work_.setZero(n, n);
  next_.setZero(n, n);
  w_nz_.assign(static_cast<size_t>(nb * nb), 0);
  p_mask_.assign(static_cast<size_t>(nb * nb), 1);
  use_mask_ = false;
  task_ok_.assign(o_tasks_.size(), 1);

  // Cost model (dense P): multiply-adds count 2 flops, scalings 1.
  double flops = 0.0, bytes = 0.0;
  auto sz = [&](Eigen::Index b) { return static_cast<double>(part_.size(b)); };
  for (const auto& [i, l] : w_tasks_) {
    for (Eigen::Index t = phi_row_[static_cast<size_t>(i)];
         t < phi_row_[static_cast<size_t>(i) + 1]; ++t) {
      const KBlock& b = phi_[static_cast<size_t>(t)];
      flops += (b.kind == BlockKind::kDense ? 2.0 * sz(b.col) : 1.0) * sz(i) * sz(l);
    }
  }
  for (size_t task = 0; task < o_tasks_.size(); ++task) {
    const auto [i, j] = o_tasks_[task];
    bytes += 8.0 * sz(i) * sz(j) * 2.0;  // P read once, P+ written once (upper blocks)
    if (fused_[task]) {
      flops += 2.0 * sz(i) * sz(j);
      continue;
    }
    for (Eigen::Index t = phi_row_[static_cast<size_t>(j)];
         t < phi_row_[static_cast<size_t>(j) + 1]; ++t) {
      const KBlock& b = phi_[static_cast<size_t>(t)];
      flops += (b.kind == BlockKind::kDense ? 2.0 * sz(b.col) : 1.0) * sz(i) * sz(j);
    }
  }
  for (const KBlock& b : phi_)
    if (b.kind == BlockKind::kDense) bytes += 8.0 * sz(b.row) * sz(b.col);
  for (const KBlock& b : qd_)
    bytes += 8.0 * (b.kind == BlockKind::kDense ? sz(b.row) * sz(b.col) : sz(b.row));
  flops_per_step_ = flops;
  bytes_per_step_ = bytes;
  PrepareDiagonalTail();
  n_ = n;
}

void BlockPropagator::PrepareDiagonalTail() {
  tail_kernel_ = false;
  head_.clear();
  head_of_.clear();
  qs_start_.clear();
  qs_row_.clear();
  qs_val_.clear();
  panel_ok_.clear();
  if (!options_.diagonal_tail) return;
  const Eigen::Index n = phi_dense_.rows();
  std::vector<unsigned char> off(static_cast<size_t>(n), 0);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i)
      if (i != j && phi_dense_(i, j) != 0.0) off[static_cast<size_t>(i)] = 1;
  for (Eigen::Index i = 0; i < n; ++i)
    if (off[static_cast<size_t>(i)]) head_.push_back(i);
  const auto h = static_cast<Eigen::Index>(head_.size());
  if (4 * h > n) {  // mostly dense rows: the general block kernel is the better fit
    head_.clear();
    return;
  }
  head_of_.assign(static_cast<size_t>(n), -1);
  for (Eigen::Index k = 0; k < h; ++k) head_of_[static_cast<size_t>(head_[static_cast<size_t>(k)])] = k;
  tail_d_.setZero(n);
  for (Eigen::Index i = 0; i < n; ++i)
    if (head_of_[static_cast<size_t>(i)] < 0) tail_d_(i) = phi_dense_(i, i);
  phi_head_.resize(h, n);
  qd_head_.resize(h, n);
  for (Eigen::Index k = 0; k < h; ++k) {
    phi_head_.row(k) = phi_dense_.row(head_[static_cast<size_t>(k)]);
    qd_head_.row(k) = qd_dense_.row(head_[static_cast<size_t>(k)]);
  }
  // Qd on tail x tail, both triangles (qd_dense_ is exactly symmetric), compressed by columns.
  qs_start_.assign(static_cast<size_t>(n) + 1, 0);
  for (Eigen::Index j = 0; j < n; ++j) {
    if (head_of_[static_cast<size_t>(j)] < 0)
      for (Eigen::Index i = 0; i < n; ++i)
        if (head_of_[static_cast<size_t>(i)] < 0 && qd_dense_(i, j) != 0.0) {
          qs_row_.push_back(i);
          qs_val_.push_back(qd_dense_(i, j));
        }
    qs_start_[static_cast<size_t>(j) + 1] = static_cast<Eigen::Index>(qs_row_.size());
  }
  qd_head_t_ = qd_head_.transpose();
  phi_head_t_ = phi_head_.transpose();
  t_.setZero(n, h);
  phh_.setZero(h, h);
  kernels_ = &internal::SelectTailKernels();
  if (!options_.diagonal_tail_isa.empty()) {
    int count = 0;
    const internal::TailKernels* all = internal::AvailableTailKernels(&count);
    for (int v = 0; v < count; ++v)
      if (options_.diagonal_tail_isa == all[v].name) kernels_ = &all[v];
  }
  // Small n: P and the result (2 x 8 n^2 bytes) stay in L1/L2, so one task over all rows (no
  // scalar leftover rows: the last vector overlaps) and no software prefetch. Larger n: tasks
  // of 64 rows, a multiple of every kernel's vector length, with prefetch.
  small_ = n <= kSmallDim;
  panel_width_ = small_ ? n : 64;
  panel_ok_.assign(static_cast<size_t>((n + panel_width_ - 1) / panel_width_), 1);
  tail_kernel_ = true;
  const double dn = static_cast<double>(n), dh = static_cast<double>(h), ds = dn - dh;
  flops_per_step_ = 2.0 * dh * dn * dn + 2.0 * dn * dn + 2.0 * dh * ds + 2.0 * dh * dh * dn;
  bytes_per_step_ = 8.0 * (2.0 * dn * dn + 2.0 * dh * dn) + 16.0 * static_cast<double>(qs_val_.size());
}

std::string BlockPropagator::kernel() const {
  return tail_kernel_ ? std::string("diagonal-tail/") + kernels_->name
                      : std::string("block");
}

bool BlockPropagator::TailRows(Eigen::Index task, const Matrix& P, Matrix* next) {
  const Eigen::Index n = n_;
  const Eigen::Index i0 = task * panel_width_, i1 = std::min(n, i0 + panel_width_);
  internal::TailKernelArgs args;
  args.n = n;
  args.h = static_cast<Eigen::Index>(head_.size());
  args.P = P.data();
  args.next = next->data();
  args.phi_h = phi_head_.data();
  args.d = tail_d_.data();
  args.tt = t_.data();
  args.head = head_.data();
  args.qht = qd_head_t_.data();
  args.prefetch = !small_;
  // Column blocks of 256: the task's rows of a block (<= 128 KiB) stay in cache and its pages
  // in the TLB while every vector of rows sweeps it. The last block also writes the head
  // columns P+_{i,H_k} = T_{k i} d_i + Qd_{H_k i} (their mirror is written after all tasks).
  bool ok = true;
  constexpr Eigen::Index kColumnBlock = 256;
  for (Eigen::Index r0 = 0; r0 < n; r0 += kColumnBlock)
    ok = kernels_->rows(args, i0, i1, r0, std::min(n, r0 + kColumnBlock)) && ok;
  if (qs_row_.empty()) return ok;
  double* out = next->data();
  // Non-finite check by the exponent bits (all ones: adding one exponent unit carries into the
  // sign bit), accumulated without branches.
  std::uint64_t bad = 0;
  // Qd_SS rows i of the task (= columns i of the symmetric CSC; head columns hold none).
  for (Eigen::Index i = i0; i < i1; ++i)
    for (Eigen::Index q = qs_start_[static_cast<size_t>(i)];
         q < qs_start_[static_cast<size_t>(i) + 1]; ++q) {
      double& v = out[qs_row_[static_cast<size_t>(q)] * n + i];
      v += qs_val_[static_cast<size_t>(q)];
      bad |= (std::bit_cast<std::uint64_t>(v) & kExponentBits) + kExponentUnit;
    }
  return ok && (bad >> 63) == 0;
}

bool BlockPropagator::TailStep(const Matrix& P, Matrix* next) {
  const auto tasks = static_cast<Eigen::Index>(panel_ok_.size());
  if (options_.num_threads != 1 && n_ >= options_.diagonal_tail_parallel_min_dim && tasks > 1) {
    // Each task is a fixed set of rows: the result does not depend on the thread count.
    internal::WithThreads(options_.num_threads, [&] {
      tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, tasks, 1),
                        [&](const tbb::blocked_range<Eigen::Index>& r) {
                          for (Eigen::Index t = r.begin(); t != r.end(); ++t)
                            panel_ok_[static_cast<size_t>(t)] = TailRows(t, P, next) ? 1 : 0;
                        },
                        tbb::simple_partitioner());
    });
  } else {
    for (Eigen::Index t = 0; t < tasks; ++t)
      panel_ok_[static_cast<size_t>(t)] = TailRows(t, P, next) ? 1 : 0;
  }
  bool ok = true;
  for (unsigned char f : panel_ok_) ok = ok && f;
  const auto h = static_cast<Eigen::Index>(head_.size());
  if (h == 0) return ok;
  const Eigen::Index n = n_;
  double* out = next->data();
  // Head rows: the mirror of the head columns, then P+_HH = T Phi_H.^T + Qd_HH from its upper
  // triangle (a <= b), written to both places: exactly symmetric.
  for (Eigen::Index k = 0; k < h; ++k) {
    const Eigen::Index r = head_[static_cast<size_t>(k)];
    for (Eigen::Index i = 0; i < n; ++i) out[i * n + r] = out[r * n + i];
  }
  kernels_->head_product(t_.data(), phi_head_t_.data(), n, h, phh_.data());
  std::uint64_t bad = 0;
  const double* phh = phh_.data();
  for (Eigen::Index b = 0; b < h; ++b) {
    const Eigen::Index rb = head_[static_cast<size_t>(b)];
    for (Eigen::Index a = 0; a <= b; ++a) {
      const Eigen::Index ra = head_[static_cast<size_t>(a)];
      const double v = phh[b * h + a] + qd_head_(a, rb);
      out[rb * n + ra] = v;
      out[ra * n + rb] = v;
      bad |= (std::bit_cast<std::uint64_t>(v) & kExponentBits) + kExponentUnit;
    }
  }
  return ok && (bad >> 63) == 0;
}

void BlockPropagator::WTask(size_t task, const Matrix& P) {
  const auto [i, l] = w_tasks_[task];
  const Eigen::Index n = n_;
  const Eigen::Index oi = part_.offset(i), si = part_.size(i);
  const Eigen::Index ol = part_.offset(l), sl = part_.size(l);
  double* w = work_.data() + ol * n + oi;
  MMap W(w, si, sl, Eigen::OuterStride<>(n));
  bool any = false;
  for (Eigen::Index t = phi_row_[static_cast<size_t>(i)]; t < phi_row_[static_cast<size_t>(i) + 1];
       ++t) {
    const KBlock& b = phi_[static_cast<size_t>(t)];
    const Eigen::Index k = b.col;
    if (use_mask_ && !p_mask_[static_cast<size_t>(k * part_.num_blocks() + l)]) continue;
    const Eigen::Index ok = part_.offset(k), sk = part_.size(k);
    // P_kl from the upper blocks: P_kl itself when k <= l, else P_lk^T.
    const bool tp = k > l;
    const double* p = tp ? P.data() + ok * n + ol : P.data() + ol * n + ok;
    if (!any) {
      W.setZero();
      any = true;
    }
    switch (b.kind) {
      case BlockKind::kZero:
        break;
      case BlockKind::kIdentity:
        if (tp) {
          W += CMap(p, sl, sk, Eigen::OuterStride<>(n)).transpose();
        } else {
          W += CMap(p, sk, sl, Eigen::OuterStride<>(n));
        }
        break;
      case BlockKind::kDiagonal: {
        const Eigen::Map<const Vector, 0, Eigen::InnerStride<>> d(b.data, si,
                                                                  Eigen::InnerStride<>(n + 1));
        if (tp) {
          W += d.asDiagonal() * CMap(p, sl, sk, Eigen::OuterStride<>(n)).transpose();
        } else {
          W += d.asDiagonal() * CMap(p, sk, sl, Eigen::OuterStride<>(n));
        }
        break;
      }
      case BlockKind::kDense:
        AddProduct(w, n, si, sl, b.data, b.ld, false, p, n, tp, sk);
        break;
    }
  }
  w_nz_[static_cast<size_t>(i * part_.num_blocks() + l)] = any ? 1 : 0;
}

void BlockPropagator::OTask(size_t task, Matrix* next) {
  const auto [i, j] = o_tasks_[task];
  const Eigen::Index n = n_;
  const Eigen::Index nb = part_.num_blocks();
  const Eigen::Index oi = part_.offset(i), si = part_.size(i);
  const Eigen::Index oj = part_.offset(j), sj = part_.size(j);
  double* out = next->data() + oj * n + oi;
  MMap O(out, si, sj, Eigen::OuterStride<>(n));
  if (use_mask_ && !p_mask_[static_cast<size_t>(i * nb + j)]) {
    O.setZero();
    return;
  }
  // Qd_ij (upper block) or zero.
  const KBlock* q = nullptr;
  {
    const auto first = qd_.begin() + qd_row_[static_cast<size_t>(i)];
    const auto last = qd_.begin() + qd_row_[static_cast<size_t>(i) + 1];
    const auto it =
        std::lower_bound(first, last, j, [](const KBlock& b, Eigen::Index c) { return b.col < c; });
    if (it != last && it->col == j) q = &*it;
  }
  if (!q) {
    O.setZero();
  } else if (q->kind == BlockKind::kDense) {
    O = CMap(q->data, si, sj, Eigen::OuterStride<>(n));
  } else {
    O.setZero();
    if (q->kind == BlockKind::kIdentity) {
      O.diagonal().setOnes();
    } else {
      O.diagonal() = Eigen::Map<const Vector, 0, Eigen::InnerStride<>>(q->data, si,
                                                                       Eigen::InnerStride<>(n + 1));
    }
  }
  if (fused_[task]) {
    // P+_ij = D_i P_ij D_j + Qd_ij (P_ij is an upper block of the current P).
    const Matrix& P = *current_;
    const CMap Pij(P.data() + oj * n + oi, si, sj, Eigen::OuterStride<>(n));
    const KBlock& bi = phi_[static_cast<size_t>(phi_row_[static_cast<size_t>(i)])];
    const KBlock& bj = phi_[static_cast<size_t>(phi_row_[static_cast<size_t>(j)])];
    using DiagMap = Eigen::Map<const Vector, 0, Eigen::InnerStride<>>;
    const bool id_i = bi.kind == BlockKind::kIdentity, id_j = bj.kind == BlockKind::kIdentity;
    if (id_i && id_j) {
      O += Pij;
    } else if (id_i) {
      O += Pij * DiagMap(bj.data, sj, Eigen::InnerStride<>(n + 1)).asDiagonal();
    } else if (id_j) {
      O += DiagMap(bi.data, si, Eigen::InnerStride<>(n + 1)).asDiagonal() * Pij;
    } else {
      O += DiagMap(bi.data, si, Eigen::InnerStride<>(n + 1)).asDiagonal() * Pij *
           DiagMap(bj.data, sj, Eigen::InnerStride<>(n + 1)).asDiagonal();
    }
  } else {
    // P+_ij += sum_l W_il Phi_jl^T.
    for (Eigen::Index t = phi_row_[static_cast<size_t>(j)];
         t < phi_row_[static_cast<size_t>(j) + 1]; ++t) {
      const KBlock& b = phi_[static_cast<size_t>(t)];
      const Eigen::Index l = b.col;
      if (!w_nz_[static_cast<size_t>(i * nb + l)]) continue;
      const Eigen::Index ol = part_.offset(l), sl = part_.size(l);
      const double* w = work_.data() + ol * n + oi;
      switch (b.kind) {
        case BlockKind::kZero:
          break;
        case BlockKind::kIdentity:
          O += CMap(w, si, sl, Eigen::OuterStride<>(n));
          break;
        case BlockKind::kDiagonal:
          O += CMap(w, si, sl, Eigen::OuterStride<>(n)) *
               Eigen::Map<const Vector, 0, Eigen::InnerStride<>>(b.data, sj,
                                                                 Eigen::InnerStride<>(n + 1))
                   .asDiagonal();
          break;
        case BlockKind::kDense:
          AddProduct(out, n, si, sj, w, n, false, b.data, b.ld, true, sl);
          break;
      }
    }
  }
  // Average the triangles of the diagonal block: exact symmetry whatever the products rounded.
  if (i == j) Symmetrize(&O);
  task_ok_[task] = O.allFinite() ? 1 : 0;
}

bool BlockPropagator::Step(const Matrix& P, Matrix* next) {
  if (tail_kernel_ && !use_mask_) return TailStep(P, next);
  current_ = &P;
  const bool parallel = options_.num_threads != 1 && n_ >= options_.parallel_min_dim;
  if (parallel) {
    // Fixed task decomposition, one task computes one block in a fixed order: the result does
    // not depend on how TBB schedules the tasks or on the number of threads.
    internal::WithThreads(options_.num_threads, [&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, w_tasks_.size()),
                        [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t t = r.begin(); t != r.end(); ++t) WTask(t, P);
                        });
      tbb::parallel_for(tbb::blocked_range<size_t>(0, o_tasks_.size()),
                        [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t t = r.begin(); t != r.end(); ++t) OTask(t, next);
                        });
    });
  } else {
    for (size_t t = 0; t < w_tasks_.size(); ++t) WTask(t, P);
    for (size_t t = 0; t < o_tasks_.size(); ++t) OTask(t, next);
  }
  for (unsigned char ok : task_ok_)
    if (!ok) return false;
  return true;
}

namespace {

/// Copies the strict upper triangle into the lower one (exact symmetry).
void MirrorUpper(Matrix* P) {
  const Eigen::Index n = P->rows();
  double* d = P->data();
  constexpr Eigen::Index kTile = 64;  // a tile and its mirror (2 x 32 KiB) stay in L1/L2
  for (Eigen::Index jb = 0; jb < n; jb += kTile)
    for (Eigen::Index ib = jb; ib < n; ib += kTile) {
      const Eigen::Index je = std::min(n, jb + kTile), ie = std::min(n, ib + kTile);
      for (Eigen::Index j = jb; j < je; ++j)
        for (Eigen::Index i = std::max(ib, j + 1); i < ie; ++i) d[j * n + i] = d[i * n + j];
    }
}

}  // namespace

PropagationSummary BlockPropagator::Run(Matrix* P, long long steps) {
  PropagationSummary summary;
  // Step() takes the head/diagonal-tail kernel exactly when this holds.
  summary.method = tail_kernel_ && !use_mask_ ? PropagationMethod::kDiagonalTail
                                              : PropagationMethod::kBlockSparse;
  summary.block_sizes = user_part_.sizes();
  const auto start = std::chrono::steady_clock::now();
  // The block kernel reads upper blocks, and the full square of diagonal blocks: mirror those.
  // The head/diagonal-tail kernel reads whole columns: mirror everything.
  if (tail_kernel_ && !use_mask_) {
    kernels_->mirror(P->data(), n_);  // writes nothing when P is already exactly symmetric
  } else {
    for (Eigen::Index b = 0; b < part_.num_blocks(); ++b) {
      const Eigen::Index o = part_.offset(b), s = part_.size(b);
      for (Eigen::Index c = 0; c < s; ++c)
        for (Eigen::Index r = c + 1; r < s; ++r) (*P)(o + r, o + c) = (*P)(o + c, o + r);
    }
  }
  long long done = 0;
  for (; done < steps; ++done) {
    if ((done & 1023) == 0 && options_.cancel.IsCancelled()) {  // stop between steps
      summary.status = Status::kCancelled;
      summary.message = "cancelled after " + std::to_string(done) + " of " +
                        std::to_string(steps) + " steps";
      break;
    }
    if (!Step(*P, &next_)) {
      summary.status = Status::kOverflow;
      summary.message = "P became non-finite at step " + std::to_string(done + 1) + " of " +
                        std::to_string(steps) + " (Phi is unstable or P0/Qd too large)";
      break;
    }
    P->swap(next_);
  }
  summary.steps = done;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary.seconds_per_step = done > 0 ? summary.seconds / static_cast<double>(done) : 0.0;
  return summary;
}

PropagationSummary BlockPropagator::Propagate(Matrix* P, long long steps) {
  if (!prepared()) throw InputError("BlockPropagator: Prepare() was not called");
  if (!P) throw InputError("BlockPropagator: P must not be null");
  if (P->rows() != n_ || P->cols() != n_)
    throw InputError("P is " + SizeText(*P) + " but Phi is " + std::to_string(n_) +
                                " x " + std::to_string(n_));
  if (steps < 0) throw InputError("steps must be >= 0, got " + std::to_string(steps));
  use_mask_ = false;
  PropagationSummary summary = Run(P, steps);
  if (!tail_kernel_) MirrorUpper(P);  // the head/diagonal-tail kernel writes both triangles
  return summary;
}

namespace {

/// Block pattern of a matrix on a partition (nb x nb, row-major bools).
std::vector<unsigned char> PatternOf(const BlockSparseMatrix& M) {
  const Eigen::Index nb = M.partition().num_blocks();
  std::vector<unsigned char> s(static_cast<size_t>(nb * nb), 0);
  for (const auto& b : M.blocks()) {
    s[static_cast<size_t>(b.row * nb + b.col)] = 1;
    if (M.symmetric()) s[static_cast<size_t>(b.col * nb + b.row)] = 1;
  }
  return s;
}

}  // namespace

void BlockPropagator::ExtendPattern(BlockSparseMatrix* P) {
  if (!prepared()) throw InputError("BlockPropagator: Prepare() was not called");
  if (!P || !P->symmetric() || P->partition() != user_part_)
    throw InputError("ExtendPattern: P must be symmetric on Phi's partition " +
                                user_part_.ToString());
  const Eigen::Index nb = user_part_.num_blocks();
  // User-level patterns of Phi and Qd, from the dense copies.
  std::vector<unsigned char> phi(static_cast<size_t>(nb * nb), 0), s = PatternOf(*P);
  for (Eigen::Index r = 0; r < nb; ++r)
    for (Eigen::Index c = 0; c < nb; ++c) {
      const auto blk = [&](const Matrix& M) {
        return M.block(user_part_.offset(r), user_part_.offset(c), user_part_.size(r),
                       user_part_.size(c));
      };
      if (user_part_.size(r) == 0 || user_part_.size(c) == 0) continue;
      if (Classify(blk(phi_dense_)) != BlockKind::kZero) phi[static_cast<size_t>(r * nb + c)] = 1;
      if (Classify(blk(qd_dense_)) != BlockKind::kZero) s[static_cast<size_t>(r * nb + c)] = 1;
    }
  // Fixed point of S <- S u pattern(Phi S Phi^T) (monotone on a finite set: terminates).
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<unsigned char> t(static_cast<size_t>(nb * nb), 0);  // pattern(Phi S)
    for (Eigen::Index i = 0; i < nb; ++i)
      for (Eigen::Index k = 0; k < nb; ++k)
        if (phi[static_cast<size_t>(i * nb + k)])
          for (Eigen::Index l = 0; l < nb; ++l)
            if (s[static_cast<size_t>(k * nb + l)]) t[static_cast<size_t>(i * nb + l)] = 1;
    for (Eigen::Index i = 0; i < nb; ++i)
      for (Eigen::Index j = 0; j < nb; ++j) {
        if (s[static_cast<size_t>(i * nb + j)]) continue;
        for (Eigen::Index l = 0; l < nb; ++l)
          if (t[static_cast<size_t>(i * nb + l)] && phi[static_cast<size_t>(j * nb + l)]) {
            s[static_cast<size_t>(i * nb + j)] = 1;
            changed = true;
            break;
          }
      }
  }
  for (Eigen::Index r = 0; r < nb; ++r)
    for (Eigen::Index c = 0; c < nb; ++c)
      if (user_part_.size(r) == 0 || user_part_.size(c) == 0)
        s[static_cast<size_t>(r * nb + c)] = 0;
  for (Eigen::Index r = 0; r < nb; ++r)
    for (Eigen::Index c = r; c < nb; ++c)
      if (s[static_cast<size_t>(r * nb + c)]) P->MakeDense(r, c);
  closed_pattern_ = std::move(s);
}

PropagationSummary BlockPropagator::Propagate(BlockSparseMatrix* P, long long steps) {
  if (!prepared()) throw InputError("BlockPropagator: Prepare() was not called");
  if (!P) throw InputError("BlockPropagator: P must not be null");
  if (!P->symmetric())
    throw InputError("BlockPropagator: block-sparse P must have symmetric storage");
  if (P->partition() != user_part_)
    throw InputError("P is on partition " + P->partition().ToString() + " but Phi on " +
                                user_part_.ToString());
  if (steps < 0) throw InputError("steps must be >= 0, got " + std::to_string(steps));
  // Is P's pattern the closed pattern of the last ExtendPattern(), every block dense? Then
  // nothing needs to change (and nothing is allocated); otherwise extend once.
  bool closed = !closed_pattern_.empty();
  {
    const Eigen::Index unb = user_part_.num_blocks();
    Eigen::Index expected = 0;
    for (Eigen::Index r = 0; closed && r < unb; ++r)
      for (Eigen::Index c = r; c < unb; ++c)
        expected += closed_pattern_.empty() ? 0 : closed_pattern_[static_cast<size_t>(r * unb + c)];
    if (closed && expected != P->num_stored_blocks()) closed = false;
    for (const auto& b : P->blocks()) {
      if (!closed) break;
      if (b.kind != BlockKind::kDense || !closed_pattern_[static_cast<size_t>(b.row * unb + b.col)])
        closed = false;
    }
  }
  if (!closed) ExtendPattern(P);
  // Mask on the refined partition, and gather P's upper blocks into the dense buffer.
  const Eigen::Index nb = part_.num_blocks();
  for (Eigen::Index a = 0; a < nb; ++a)
    for (Eigen::Index b = 0; b < nb; ++b) {
      Eigen::Index ua = user_of_[static_cast<size_t>(a)], ub = user_of_[static_cast<size_t>(b)];
      if (ua > ub) std::swap(ua, ub);
      p_mask_[static_cast<size_t>(a * nb + b)] = P->Find(ua, ub) != nullptr;
    }
  if (dense_p_.rows() != n_) dense_p_.setZero(n_, n_);
  for (const auto& b : P->blocks())
    dense_p_.block(user_part_.offset(b.row), user_part_.offset(b.col), b.dense.rows(),
                   b.dense.cols()) = b.dense;
  use_mask_ = true;
  PropagationSummary summary = Run(&dense_p_, steps);
  use_mask_ = false;
  for (Eigen::Index t = 0; t < P->num_stored_blocks(); ++t) {
    BlockSparseMatrix::Block& b = P->mutable_block(t);
    b.dense = dense_p_.block(user_part_.offset(b.row), user_part_.offset(b.col), b.dense.rows(),
                             b.dense.cols());
  }
  return summary;
}

// ------------------------------------------------------------------------------ one call

PropagationSummary PropagateBlockSparse(const Matrix& Phi, const Matrix& Qd, Matrix* P,
                                        long long steps, const BlockPartition* partition,
                                        const BlockPropagatorOptions& options) {
  RequirePropagationInputs(Phi, Qd, P, steps);
  if (!IsExactlySymmetric(Qd) || !IsExactlySymmetric(*P))
    throw InputError("the block-sparse kernel needs an exactly symmetric P0 and Qd");
  const BlockPartition part = partition ? *partition : DetectPartition(Phi);
  if (part.dim() != Phi.rows())
    throw InputError("block partition " + part.ToString() + " has " +
                                std::to_string(part.dim()) + " states but Phi is " + SizeText(Phi));
  BlockPropagator prop(
      BlockSparseMatrix::FromDense(Phi, part),
      BlockSparseMatrix::FromDense(Qd, part, BlockSparseMatrix::Storage::kSymmetricUpper), options);
  return prop.Propagate(P, steps);
}

}  // namespace covprop
