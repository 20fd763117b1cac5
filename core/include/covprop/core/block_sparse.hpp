#pragma once
/// \file
/// Block-sparse matrices: dense Eigen blocks on a sparse block pattern over a block partition.
///
/// A square n x n matrix M is cut by a partition n = s_0 + s_1 + ... + s_{B-1} (contiguous
/// ranges of states, e.g. StateLayout::BlockSizes()) into B x B blocks M_rc of size s_r x s_c.
/// Only the blocks that are not exactly zero are stored, each with its kind:
///   - kIdentity  M_rc = I (square blocks only, on or off the block diagonal; nothing stored),
///   - kDiagonal  M_rc = diag(d) (square blocks only; d stored; off-diagonal square blocks
///                such as the dt*I that couples position to velocity may be diagonal too),
///   - kDense     a dense s_r x s_c Eigen matrix.
/// The symmetric variant (Storage::kSymmetricUpper, for covariances) stores only the blocks with
/// r <= c; M_cr = M_rc^T is implied, and a stored diagonal block M_rr holds the full (symmetric)
/// square, so that block products never have to mirror it.
///
/// Blocks are kept sorted by (row, col) (block CSR), so a block row is a contiguous range of
/// blocks(). Building (Set*, FromDense) allocates; the product hooks Multiply() and
/// MultiplyTransposedRight() do not allocate when the output already has the right size.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/SparseCore>

#include "covprop/core/types.hpp"

namespace covprop {

/// What a block of a BlockSparseMatrix is. kZero blocks are never stored.
enum class BlockKind : std::uint8_t { kZero, kIdentity, kDiagonal, kDense };
const char* ToString(BlockKind kind);

/// A partition of 0..n-1 into contiguous blocks. Blocks of size 0 are allowed (they hold no
/// state, like an empty StateLayout block) and are skipped by every kernel.
class BlockPartition {
 public:
  BlockPartition() = default;
  /// Throws covprop::InputError when a size is negative.
  explicit BlockPartition(std::vector<Eigen::Index> sizes);
  /// Blocks of `block_size` states (the last one shorter); n >= 0, block_size >= 1.
  static BlockPartition Uniform(Eigen::Index n, Eigen::Index block_size);
  /// One block of n states.
  static BlockPartition Single(Eigen::Index n) { return BlockPartition({n}); }

  Eigen::Index dim() const { return offsets_.empty() ? 0 : offsets_.back(); }
  Eigen::Index num_blocks() const { return static_cast<Eigen::Index>(sizes_.size()); }
  Eigen::Index size(Eigen::Index b) const { return sizes_[static_cast<size_t>(b)]; }
  Eigen::Index offset(Eigen::Index b) const { return offsets_[static_cast<size_t>(b)]; }
  const std::vector<Eigen::Index>& sizes() const { return sizes_; }
  /// Block that holds state i (0 <= i < dim(); the first non-empty block holding it).
  Eigen::Index BlockOf(Eigen::Index i) const;
  /// "[9, 60]" for messages.
  std::string ToString() const;

  bool operator==(const BlockPartition& other) const { return sizes_ == other.sizes_; }
  bool operator!=(const BlockPartition& other) const { return !(*this == other); }

 private:
  std::vector<Eigen::Index> sizes_;
  std::vector<Eigen::Index> offsets_{0};  // offsets_[b] = first state of block b; back() = n
};

/// Which exact structures FromDense() recognizes (all comparisons exact: no tolerance, so the
/// block-sparse matrix equals the dense one bit for bit).
struct BlockDetectionOptions {
  bool detect_identity = true;  ///< square blocks equal to I become kIdentity
  bool detect_diagonal = true;  ///< square blocks with zero off-diagonal become kDiagonal

  /// Always true: every combination of the two switches is meaningful (identity detection
  /// without diagonal detection finds identity blocks only). Kept for the uniform vocabulary
  /// (`docs/architecture.md#api-vocabulary`); `error` may be null.
  bool IsValid(std::string* error) const;
};

/// A square block-sparse matrix (see the file comment).
class BlockSparseMatrix {
 public:
  enum class Storage {
    kGeneral,          ///< every non-zero block stored
    kSymmetricUpper,   ///< blocks r <= c stored, M_cr = M_rc^T (covariances)
  };

  /// One stored block. `dense` is used by kDense (s_r x s_c), `diagonal` by kDiagonal (s_r).
  struct Block {
    Eigen::Index row = 0;
    Eigen::Index col = 0;
    BlockKind kind = BlockKind::kDense;
    Matrix dense;
    Vector diagonal;
  };

  BlockSparseMatrix() = default;
  /// The zero matrix on this partition.
  explicit BlockSparseMatrix(BlockPartition partition, Storage storage = Storage::kGeneral);

  /// Splits M on the partition, dropping exactly-zero blocks and detecting identity and
  /// diagonal blocks exactly. With kSymmetricUpper only the upper blocks of M are read, and a
  /// diagonal block is taken from its upper triangle (mirrored), like LAPACK's uplo = 'U'.
  /// Throws covprop::InputError when M is not square, its size differs from the partition's or
  /// the options are not valid.
  static BlockSparseMatrix FromDense(const Matrix& M, const BlockPartition& partition,
                                     Storage storage = Storage::kGeneral,
                                     const BlockDetectionOptions& options = {});

  Eigen::Index rows() const { return partition_.dim(); }
  Eigen::Index cols() const { return partition_.dim(); }
  const BlockPartition& partition() const { return partition_; }
  Storage storage() const { return storage_; }
  bool symmetric() const { return storage_ == Storage::kSymmetricUpper; }

  /// Stored blocks, sorted by (row, col).
  const std::vector<Block>& blocks() const { return blocks_; }
  /// Stored blocks of block row r: indices [RowBegin(r), RowEnd(r)) into blocks().
  Eigen::Index RowBegin(Eigen::Index r) const { return row_start_[static_cast<size_t>(r)]; }
  Eigen::Index RowEnd(Eigen::Index r) const { return row_start_[static_cast<size_t>(r) + 1]; }
  Eigen::Index num_stored_blocks() const { return static_cast<Eigen::Index>(blocks_.size()); }
  /// Stored block t, to change its values in place (never its row, col, kind or size).
  Block& mutable_block(Eigen::Index t) { return blocks_[static_cast<size_t>(t)]; }

  /// The stored block (r, c), or nullptr (zero block; for symmetric storage and r > c the
  /// transposed block (c, r) is what is stored, look that up instead).
  const Block* Find(Eigen::Index r, Eigen::Index c) const;
  Block* Find(Eigen::Index r, Eigen::Index c);
  /// Kind of block (r, c) of the full matrix (for symmetric storage, r > c gives the kind of
  /// the stored (c, r)).
  BlockKind Kind(Eigen::Index r, Eigen::Index c) const;
  /// Block (r, c) of the full matrix as a dense s_r x s_c matrix (allocates).
  Matrix BlockDense(Eigen::Index r, Eigen::Index c) const;

  /// Sets block (r, c). Identity and diagonal need a square block (s_r == s_c); for symmetric
  /// storage r <= c
  /// is required and a dense diagonal block is stored as given (callers pass a symmetric one).
  /// Throws covprop::InputError for wrong sizes or indices.
  void SetDense(Eigen::Index r, Eigen::Index c, const Matrix& value);
  void SetDiagonal(Eigen::Index r, Eigen::Index c, const Vector& diagonal);
  void SetIdentity(Eigen::Index r, Eigen::Index c);
  /// Removes block (r, c) (it becomes zero).
  void SetZero(Eigen::Index r, Eigen::Index c);
  /// Ensures block (r, c) is stored as kDense (converting identity/diagonal, inserting a zero
  /// dense block) and returns it; used to fix a pattern before allocation-free loops.
  Block& MakeDense(Eigen::Index r, Eigen::Index c);

  /// Dense n x n copy (both triangles for symmetric storage).
  Matrix ToDense() const;
  /// Eigen CSC copy with the exact non-zeros (zeros inside dense blocks are dropped). For
  /// symmetric storage `upper_only` keeps just the upper triangle (CHOLMOD stype = 1);
  /// otherwise both triangles are written.
  Eigen::SparseMatrix<double> ToSparse(bool upper_only = false) const;

  /// Product hook Y = M X (X n x k). Y is resized when needed (no allocation if it already is
  /// n x k). X and Y must not alias.
  void Multiply(const Matrix& X, Matrix* Y) const;
  /// Product hook Y = X M^T (X k x n).
  void MultiplyTransposedRight(const Matrix& X, Matrix* Y) const;
  /// y = M x.
  Vector operator*(const Vector& x) const;

  /// Number of stored values (dense entries + diagonal entries).
  long long StoredValues() const;
  /// Every stored value finite.
  bool AllFinite() const;

 private:
  void Insert(Block block);
  void RebuildRowIndex();
  void CheckBlockIndex(Eigen::Index r, Eigen::Index c, const char* what) const;

  BlockPartition partition_;
  Storage storage_ = Storage::kGeneral;
  std::vector<Block> blocks_;
  std::vector<Eigen::Index> row_start_{0};
};

/// Options of DetectPartition().
struct PartitionDetectionOptions {
  /// A state whose row of Phi has more than this many off-diagonal non-zeros is a "hub"
  /// (navigation state: driven by many states); 0 means max(8, n / 8).
  Eigen::Index hub_threshold = 0;
  /// Consecutive 1 x 1 blocks with no coupling between them are merged into one block (which
  /// is then diagonal) so that diagonal sensor states do not become thousands of tiny blocks.
  bool merge_singletons = true;

  /// False (and a one-line reason naming the field in *error, if not null) for
  /// hub_threshold < 0.
  bool IsValid(std::string* error) const;
};

/// Chooses a block partition from the exact sparsity pattern of a plain Phi (Matrix Market):
///  1. lead = [0, m), m = 1 + the largest index of a hub state (0 when there is none): the
///     dense "navigation" part, one block;
///  2. the trailing states [m, n) are split at every position p that no entry Phi_ij with
///     i, j >= m crosses (i < p <= j or j < p <= i): the finest contiguous partition for which
///     the trailing part of Phi is block diagonal (its contiguous connected components);
///  3. runs of consecutive 1 x 1 components are merged (their Phi block is then diagonal).
/// Throws covprop::InputError when Phi is not square or the options are not valid.
BlockPartition DetectPartition(const Matrix& Phi, const PartitionDetectionOptions& options = {});

}  // namespace covprop
