#pragma once
/// \file
/// Block-sparse covariance propagation \f$P \leftarrow \Phi P \Phi^T + Q_d\f$.
///
/// With \f$\Phi\f$ and \f$Q_d\f$ block-sparse on one partition and P symmetric (dense storage, or
/// a symmetric BlockSparseMatrix), one step computes, for block rows i and the needed columns l,
/// \f[ W_{il} = \sum_k \Phi_{ik} P_{kl}, \qquad
///     P^{+}_{ij} = \sum_l W_{il} \Phi_{jl}^T + Q_{d,ij} \quad (j \ge i \text{ only}), \f]
/// where a zero \f$\Phi\f$ block costs nothing, an identity block is a copy and a diagonal block
/// a row/column scaling; \f$P_{kl}\f$ with k > l is read as \f$P_{lk}^T\f$ (upper blocks only).
/// \f$W_{il}\f$ is formed only for columns l some \f$\Phi_{jl}\f$ with j >= i needs.
/// Diagonal result blocks are averaged with their transpose, so P stays exactly symmetric.
///
/// Blocks larger than Options::max_block are split internally (sub-blocks of an identity,
/// diagonal or dense block keep their kind or are zero), which gives cache-sized work and block
/// rows for TBB. Each block row is one task computed in a fixed order, so the result does not
/// depend on the number of threads. Prepare() allocates every buffer; the step loop allocates
/// nothing.

#include <string>
#include <vector>

#include "covprop/core/block_sparse.hpp"
#include "covprop/core/cancel.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/propagation.hpp"

namespace covprop::internal {
struct TailKernels;
}

namespace covprop {

/// Settings of BlockPropagator.
struct BlockPropagatorOptions {
  /// Blocks with more states are split into pieces of at most this many (>= 1).
  Eigen::Index max_block = 96;
  /// Threads over block rows when n >= parallel_min_dim: 0 = TBB's default (all cores), 1 =
  /// serial, k > 1 = at most k (results are bitwise identical either way).
  int num_threads = 0;
  /// Per-call cancellation (core/cancel.hpp): a cancelled token (or the process-wide request)
  /// stops the run with Status::kCancelled at the next check.
  CancellationToken cancel;
  /// States from which the block kernel uses TBB (>= 0).
  Eigen::Index parallel_min_dim = 300;
  /// Use the head/diagonal-tail kernel on dense P when every row of Phi outside a set H of
  /// "head" rows is diagonal (sensor states with scalar dynamics) and |H| <= n / 4; see the class
  /// comment. Off: the general block kernel always runs (same result to rounding).
  bool diagonal_tail = true;
  /// The head/diagonal-tail kernel uses TBB when n >= this (and num_threads != 1): below it one
  /// core streams P faster than two share it (measured in docs/benchmarks.md). >= 0.
  Eigen::Index diagonal_tail_parallel_min_dim = 1000;
  /// Instruction set of the head/diagonal-tail kernel: empty (default) for the fastest this CPU
  /// runs, else "avx512", "avx2" or "baseline" (tests and benchmarks; one this CPU lacks is
  /// invalid).
  std::string diagonal_tail_isa;

  /// False (and a one-line reason naming the field in *error, if not null) for max_block < 1,
  /// num_threads < 0, a negative parallel_min_dim or diagonal_tail_parallel_min_dim, or a
  /// diagonal_tail_isa this CPU does not run (so the answer for that field depends on the CPU).
  bool IsValid(std::string* error) const;
};

/// A prepared propagator for one constant (Phi, Qd): workspace allocated once, then any number
/// of allocation-free steps on dense or block-sparse P.
///
/// Head/diagonal-tail kernel (dense P, Options::diagonal_tail): when the rows of Phi outside a
/// small set H are diagonal, \f$\Phi_{ij} = d_i \delta_{ij}\f$ for i in the tail S, one step is
/// \f[ T = \Phi_{H\cdot} P, \quad P^+_{ij} = (d_i d_j) P_{ij} + Q_{d,ij} \;(i, j \in S), \quad
///     P^+_{Hj} = T_{\cdot j} d_j + Q_{d,Hj} \;(j \in S), \quad
///     P^+_{HH} = T \Phi_{H\cdot}^T + Q_{d,HH}, \f]
/// i.e. one |H| x n x n product fused with one elementwise pass over P (a vector kernel for
/// AVX-512, AVX2 or baseline x86-64, chosen from the CPU; TBB over fixed row ranges): each entry
/// of P is read once and written once.
/// The tail part of Qd is kept sparse. Exactly symmetric: \f$d_i d_j\f$ is computed as one
/// product for both triangles, the H x S part is written once to both places and the H x H
/// block is computed on and above its diagonal and written to both triangles. Before the first
/// step a mirror kernel copies the upper triangle of P into the lower one where they differ
/// (it writes nothing for the exactly symmetric P a previous call returned). Up to kSmallDim
/// states the step is one task without software prefetch.
class BlockPropagator {
 public:
  BlockPropagator() = default;
  /// Same as Prepare().
  BlockPropagator(const BlockSparseMatrix& Phi, const BlockSparseMatrix& Qd,
                  const BlockPropagatorOptions& options = {});

  /// Takes Phi (general storage) and Qd (symmetric storage; general storage is accepted and its
  /// upper blocks are used) on the same partition, refines the partition (max_block) and
  /// allocates the workspace. Throws covprop::InputError for a partition or size mismatch,
  /// a symmetric-storage Phi, non-finite entries or invalid options
  /// ("BlockPropagatorOptions: ...").
  void Prepare(const BlockSparseMatrix& Phi, const BlockSparseMatrix& Qd,
               const BlockPropagatorOptions& options = {});

  bool prepared() const { return n_ > 0; }
  Eigen::Index dim() const { return n_; }
  /// The kernel's (refined) partition.
  const BlockPartition& partition() const { return part_; }

  /// `steps` steps on a dense symmetric P (n x n; only its upper blocks are read; on return P
  /// is full and exactly symmetric). Stops with kOverflow when an iterate has a non-finite
  /// entry; P then holds the last finite iterate. Throws covprop::InputError for a wrong size,
  /// non-finite P, steps < 0, or when not prepared. The loop swaps P with an internal buffer of
  /// the same size, so nothing is allocated after Prepare().
  PropagationSummary Propagate(Matrix* P, long long steps = 1);

  /// As above for a symmetric block-sparse P on Phi's (unrefined) partition. On the first call
  /// with a new pattern, P's pattern is extended to the fixed point of S <- S u pattern(Phi S
  /// Phi^T) u pattern(Qd) (block structure that the recursion can ever fill), after which steps
  /// allocate nothing; blocks outside that pattern stay exactly zero.
  PropagationSummary Propagate(BlockSparseMatrix* P, long long steps = 1);

  /// Extends a symmetric P's pattern to the closure described above (allocates).
  void ExtendPattern(BlockSparseMatrix* P);

  /// The kernel a dense-P step runs: "block", or "diagonal-tail/<isa>" (isa: avx512, avx2 or
  /// baseline) for the head/diagonal-tail kernel. The summary of Propagate(Matrix*) reports the
  /// same as PropagationMethod::kBlockSparse or kDiagonalTail; Propagate(BlockSparseMatrix*)
  /// always runs the block kernel (kBlockSparse).
  std::string kernel() const;
  /// Number of head rows |H| of the head/diagonal-tail kernel (0 when it is not used).
  Eigen::Index head_rows() const { return tail_kernel_ ? static_cast<Eigen::Index>(head_.size()) : 0; }

  /// Flops of one step as the kernel does them (multiply-adds count 2; scalings 1).
  double FlopsPerStep() const { return flops_per_step_; }
  /// Bytes of matrix data read and written by one step (each block once; a lower bound on
  /// memory traffic).
  double BytesPerStep() const { return bytes_per_step_; }

 private:
  struct KBlock {  // one non-zero block of Phi or Qd on the refined partition
    Eigen::Index row = 0, col = 0;
    BlockKind kind = BlockKind::kZero;
    const double* data = nullptr;  // dense: column-major, leading dimension ld; diagonal: vector
    Eigen::Index ld = 0;
  };
  struct Task {
    Eigen::Index a = 0, b = 0;  // block row, block column
  };
  void WTask(size_t task, const Matrix& P);  // W_il
  void OTask(size_t task, Matrix* next);     // P+_ij, j >= i
  bool Step(const Matrix& P, Matrix* next);  // false: non-finite result
  PropagationSummary Run(Matrix* P, long long steps);
  void PrepareDiagonalTail();
  bool TailRows(Eigen::Index task, const Matrix& P, Matrix* next);  // false: non-finite
  bool TailStep(const Matrix& P, Matrix* next);

  /// Up to this many states the head/diagonal-tail kernel runs as one task without prefetch.
  static constexpr Eigen::Index kSmallDim = 128;

  Eigen::Index n_ = 0;
  BlockPartition part_;       // refined
  BlockPartition user_part_;  // Phi's partition
  BlockPropagatorOptions options_;
  Matrix phi_dense_;  // refined dense blocks point into these copies
  Matrix qd_dense_;
  Vector phi_diag_;                    // diagonal of Phi (diagonal / identity blocks read it)
  std::vector<KBlock> phi_;            // sorted by (row, col)
  std::vector<Eigen::Index> phi_row_;  // CSR over phi_
  std::vector<KBlock> qd_;             // upper blocks of Qd, sorted by (row, col)
  std::vector<Eigen::Index> qd_row_;
  std::vector<unsigned char> diag_only_;  // block row has one identity/diagonal block at (i, i)
  std::vector<unsigned char> fused_;      // per o-task: P+_ij = D_i P_ij D_j + Qd_ij
  const Matrix* current_ = nullptr;       // the P of the step in progress
  std::vector<Task> w_tasks_;             // (i, l) for W
  std::vector<Task> o_tasks_;             // (i, j), j >= i, for P+
  std::vector<unsigned char> w_nz_;       // W_il formed (else zero), nb x nb
  std::vector<unsigned char> task_ok_;    // per o-task: block finite
  std::vector<Eigen::Index> user_of_;     // refined block -> user block
  std::vector<unsigned char> closed_pattern_;  // user-level closed pattern (ExtendPattern)
  Matrix work_;                                // W
  Matrix next_;                                // P+
  Matrix dense_p_;                             // gather buffer for block-sparse P
  std::vector<unsigned char> p_mask_;  // block (k, l) of P possibly non-zero (block-sparse P)
  bool use_mask_ = false;
  // Head/diagonal-tail kernel (empty head_of_ when not used).
  bool tail_kernel_ = false;
  std::vector<Eigen::Index> head_;          // H: rows of Phi with an off-diagonal entry
  std::vector<Eigen::Index> head_of_;       // state -> position in H, or -1 (tail)
  Vector tail_d_;                           // d_i = Phi_ii for tail states, 0 for head states
  Matrix phi_head_;                         // Phi_H. (|H| x n)
  Matrix qd_head_;                          // Qd_H. (|H| x n)
  std::vector<Eigen::Index> qs_start_;      // CSC of Qd_SS (both triangles), n + 1
  std::vector<Eigen::Index> qs_row_;
  std::vector<double> qs_val_;
  Matrix qd_head_t_;                        // Qd_H.^T (n x |H|), for the vector kernel
  Matrix phi_head_t_;                       // Phi_H.^T (n x |H|), for the head product
  Matrix t_;                                // T^T = P Phi_H.^T (n x |H|)
  Matrix phh_;                              // T Phi_H.^T (|H| x |H|)
  Eigen::Index panel_width_ = 0;             // rows per task
  bool small_ = false;                      // n <= kSmallDim: one task, no prefetch
  const internal::TailKernels* kernels_ = nullptr;
  std::vector<unsigned char> panel_ok_;
  double flops_per_step_ = 0.0;
  double bytes_per_step_ = 0.0;
};

/// One-call block propagation of dense matrices: detects the partition (DetectPartition) unless
/// one is given, converts Phi and Qd, and runs `steps` steps on P (symmetric). Throws
/// covprop::InputError for bad sizes, non-finite input or a P0/Qd that is not exactly
/// symmetric (use Propagate() of propagation.hpp for those).
PropagationSummary PropagateBlockSparse(const Matrix& Phi, const Matrix& Qd, Matrix* P,
                                        long long steps, const BlockPartition* partition = nullptr,
                                        const BlockPropagatorOptions& options = {});

}  // namespace covprop
