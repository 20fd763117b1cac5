#include "covprop/core/block_sparse.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/internal/graph.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

namespace covprop {

const char* ToString(BlockKind kind) {
  switch (kind) {
    case BlockKind::kZero:
      return "zero";
    case BlockKind::kIdentity:
      return "identity";
    case BlockKind::kDiagonal:
      return "diagonal";
    case BlockKind::kDense:
      return "dense";
  }
  return "unknown";
}

// ------------------------------------------------------------------------- BlockPartition

BlockPartition::BlockPartition(std::vector<Eigen::Index> sizes) : sizes_(std::move(sizes)) {
  offsets_.assign(1, 0);
  offsets_.reserve(sizes_.size() + 1);
  for (size_t b = 0; b < sizes_.size(); ++b) {
    if (sizes_[b] < 0)
      throw InputError("block partition: block " + std::to_string(b) +
                                  " has negative size " + std::to_string(sizes_[b]));
    offsets_.push_back(offsets_.back() + sizes_[b]);
  }
}

BlockPartition BlockPartition::Uniform(Eigen::Index n, Eigen::Index block_size) {
  if (n < 0) throw InputError("block partition: n must be >= 0");
  if (block_size < 1) throw InputError("block partition: block size must be >= 1");
  std::vector<Eigen::Index> sizes;
  for (Eigen::Index i = 0; i < n; i += block_size) sizes.push_back(std::min(block_size, n - i));
  return BlockPartition(std::move(sizes));
}

Eigen::Index BlockPartition::BlockOf(Eigen::Index i) const {
  if (i < 0 || i >= dim())
    throw InputError("block partition: state " + std::to_string(i) + " outside 0.." +
                            std::to_string(dim() - 1));
  // First b with offsets_[b + 1] > i: the first non-empty block holding i.
  const auto it = std::upper_bound(offsets_.begin() + 1, offsets_.end(), i);
  return static_cast<Eigen::Index>(it - offsets_.begin()) - 1;
}

std::string BlockPartition::ToString() const {
  std::string s = "[";
  for (size_t b = 0; b < sizes_.size(); ++b) {
    if (b) s += ", ";
    s += std::to_string(sizes_[b]);
  }
  return s + "]";
}

// ---------------------------------------------------------------------- BlockSparseMatrix

BlockSparseMatrix::BlockSparseMatrix(BlockPartition partition, Storage storage)
    : partition_(std::move(partition)), storage_(storage) {
  row_start_.assign(static_cast<size_t>(partition_.num_blocks()) + 1, 0);
}

namespace {

bool IsZeroBlock(const Eigen::Ref<const Matrix>& b) {
  for (Eigen::Index j = 0; j < b.cols(); ++j)
    for (Eigen::Index i = 0; i < b.rows(); ++i)
      if (b(i, j) != 0.0) return false;
  return true;
}

bool OffDiagonalZero(const Eigen::Ref<const Matrix>& b) {
  for (Eigen::Index j = 0; j < b.cols(); ++j)
    for (Eigen::Index i = 0; i < b.rows(); ++i)
      if (i != j && b(i, j) != 0.0) return false;
  return true;
}

}  // namespace

bool BlockDetectionOptions::IsValid(std::string* /*error*/) const { return true; }

BlockSparseMatrix BlockSparseMatrix::FromDense(const Matrix& M, const BlockPartition& partition,
                                               Storage storage,
                                               const BlockDetectionOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("BlockDetectionOptions: " + why);
  if (M.rows() != M.cols())
    throw InputError("FromDense: matrix must be square, but it is " +
                                std::to_string(M.rows()) + " x " + std::to_string(M.cols()));
  if (M.rows() != partition.dim())
    throw InputError("FromDense: matrix is " + std::to_string(M.rows()) + " x " +
                                std::to_string(M.cols()) + " but the partition " +
                                partition.ToString() + " has " + std::to_string(partition.dim()) +
                                " states");
  BlockSparseMatrix out(partition, storage);
  const bool sym = storage == Storage::kSymmetricUpper;
  for (Eigen::Index r = 0; r < partition.num_blocks(); ++r) {
    const Eigen::Index nr = partition.size(r), or_ = partition.offset(r);
    if (nr == 0) continue;
    for (Eigen::Index c = sym ? r : 0; c < partition.num_blocks(); ++c) {
      const Eigen::Index nc = partition.size(c), oc = partition.offset(c);
      if (nc == 0) continue;
      Matrix blk = M.block(or_, oc, nr, nc);
      if (sym && r == c) {
        // Upper triangle is the truth; mirror it so the stored square is symmetric.
        for (Eigen::Index j = 0; j < nc; ++j)
          for (Eigen::Index i = j + 1; i < nr; ++i) blk(i, j) = blk(j, i);
      }
      if (IsZeroBlock(blk)) continue;
      Block b;
      b.row = r;
      b.col = c;
      const bool square = nr == nc;
      if (square && options.detect_diagonal && OffDiagonalZero(blk)) {
        Vector d = blk.diagonal();
        if (options.detect_identity && (d.array() == 1.0).all()) {
          b.kind = BlockKind::kIdentity;
        } else {
          b.kind = BlockKind::kDiagonal;
          b.diagonal = std::move(d);
        }
      } else if (square && options.detect_identity && !options.detect_diagonal &&
                 OffDiagonalZero(blk) && (blk.diagonal().array() == 1.0).all()) {
        b.kind = BlockKind::kIdentity;
      } else {
        b.kind = BlockKind::kDense;
        b.dense = std::move(blk);
      }
      out.blocks_.push_back(std::move(b));  // generated in (row, col) order
    }
  }
  out.RebuildRowIndex();
  return out;
}

void BlockSparseMatrix::RebuildRowIndex() {
  row_start_.assign(static_cast<size_t>(partition_.num_blocks()) + 1, 0);
  for (const Block& b : blocks_) ++row_start_[static_cast<size_t>(b.row) + 1];
  for (size_t r = 1; r < row_start_.size(); ++r) row_start_[r] += row_start_[r - 1];
}

void BlockSparseMatrix::CheckBlockIndex(Eigen::Index r, Eigen::Index c, const char* what) const {
  const Eigen::Index nb = partition_.num_blocks();
  if (r < 0 || c < 0 || r >= nb || c >= nb)
    throw InputError(std::string(what) + ": block (" + std::to_string(r) + ", " +
                                std::to_string(c) + ") outside the " + std::to_string(nb) + " x " +
                                std::to_string(nb) + " block grid");
  if (symmetric() && r > c)
    throw InputError(std::string(what) +
                                ": symmetric storage keeps only upper "
                                "blocks (r <= c), got (" +
                                std::to_string(r) + ", " + std::to_string(c) + ")");
}

const BlockSparseMatrix::Block* BlockSparseMatrix::Find(Eigen::Index r, Eigen::Index c) const {
  if (r < 0 || r >= partition_.num_blocks()) return nullptr;
  const auto first = blocks_.begin() + RowBegin(r), last = blocks_.begin() + RowEnd(r);
  const auto it = std::lower_bound(first, last, c,
                                   [](const Block& b, Eigen::Index col) { return b.col < col; });
  return (it != last && it->col == c) ? &*it : nullptr;
}

BlockSparseMatrix::Block* BlockSparseMatrix::Find(Eigen::Index r, Eigen::Index c) {
  return const_cast<Block*>(static_cast<const BlockSparseMatrix*>(this)->Find(r, c));
}

BlockKind BlockSparseMatrix::Kind(Eigen::Index r, Eigen::Index c) const {
  if (symmetric() && r > c) std::swap(r, c);
  const Block* b = Find(r, c);
  return b ? b->kind : BlockKind::kZero;
}

Matrix BlockSparseMatrix::BlockDense(Eigen::Index r, Eigen::Index c) const {
  const Eigen::Index nb = partition_.num_blocks();
  if (r < 0 || c < 0 || r >= nb || c >= nb)
    throw InputError("BlockDense: block index outside the block grid");
  const bool transposed = symmetric() && r > c;
  const Block* b = transposed ? Find(c, r) : Find(r, c);
  Matrix out = Matrix::Zero(partition_.size(r), partition_.size(c));
  if (!b) return out;
  switch (b->kind) {
    case BlockKind::kZero:
      break;
    case BlockKind::kIdentity:
      out.setIdentity();
      break;
    case BlockKind::kDiagonal:
      out.diagonal() = b->diagonal;
      break;
    case BlockKind::kDense:
      if (transposed) {
        out = b->dense.transpose();
      } else {
        out = b->dense;
      }
      break;
  }
  return out;
}

void BlockSparseMatrix::Insert(Block block) {
  const auto it =
      std::lower_bound(blocks_.begin(), blocks_.end(), block, [](const Block& a, const Block& b) {
        return a.row != b.row ? a.row < b.row : a.col < b.col;
      });
  if (it != blocks_.end() && it->row == block.row && it->col == block.col) {
    *it = std::move(block);
    return;
  }
  blocks_.insert(it, std::move(block));
  RebuildRowIndex();
}

void BlockSparseMatrix::SetDense(Eigen::Index r, Eigen::Index c, const Matrix& value) {
  CheckBlockIndex(r, c, "SetDense");
  if (value.rows() != partition_.size(r) || value.cols() != partition_.size(c))
    throw InputError(
        "SetDense: block (" + std::to_string(r) + ", " + std::to_string(c) + ") is " +
        std::to_string(partition_.size(r)) + " x " + std::to_string(partition_.size(c)) +
        ", value is " + std::to_string(value.rows()) + " x " + std::to_string(value.cols()));
  Block b;
  b.row = r;
  b.col = c;
  b.kind = BlockKind::kDense;
  b.dense = value;
  Insert(std::move(b));
}

void BlockSparseMatrix::SetDiagonal(Eigen::Index r, Eigen::Index c, const Vector& diagonal) {
  CheckBlockIndex(r, c, "SetDiagonal");
  if (partition_.size(r) != partition_.size(c))
    throw InputError("SetDiagonal: only square blocks");
  if (diagonal.size() != partition_.size(r))
    throw InputError("SetDiagonal: block " + std::to_string(r) + " has " +
                                std::to_string(partition_.size(r)) + " states, diagonal has " +
                                std::to_string(diagonal.size()));
  Block b;
  b.row = r;
  b.col = c;
  b.kind = BlockKind::kDiagonal;
  b.diagonal = diagonal;
  Insert(std::move(b));
}

void BlockSparseMatrix::SetIdentity(Eigen::Index r, Eigen::Index c) {
  CheckBlockIndex(r, c, "SetIdentity");
  if (partition_.size(r) != partition_.size(c))
    throw InputError("SetIdentity: only square blocks");
  Block b;
  b.row = r;
  b.col = c;
  b.kind = BlockKind::kIdentity;
  Insert(std::move(b));
}

void BlockSparseMatrix::SetZero(Eigen::Index r, Eigen::Index c) {
  CheckBlockIndex(r, c, "SetZero");
  Block* b = Find(r, c);
  if (!b) return;
  blocks_.erase(blocks_.begin() + (b - blocks_.data()));
  RebuildRowIndex();
}

BlockSparseMatrix::Block& BlockSparseMatrix::MakeDense(Eigen::Index r, Eigen::Index c) {
  CheckBlockIndex(r, c, "MakeDense");
  if (Block* b = Find(r, c)) {
    if (b->kind != BlockKind::kDense) {
      Matrix d = BlockDense(r, c);
      b->kind = BlockKind::kDense;
      b->dense = std::move(d);
      b->diagonal.resize(0);
    }
    return *b;
  }
  SetDense(r, c, Matrix::Zero(partition_.size(r), partition_.size(c)));
  return *Find(r, c);
}

Matrix BlockSparseMatrix::ToDense() const {
  const Eigen::Index n = rows();
  Matrix out = Matrix::Zero(n, n);
  for (const Block& b : blocks_) {
    const Eigen::Index o_r = partition_.offset(b.row), o_c = partition_.offset(b.col);
    const Eigen::Index nr = partition_.size(b.row), nc = partition_.size(b.col);
    auto dst = out.block(o_r, o_c, nr, nc);
    switch (b.kind) {
      case BlockKind::kZero:
        break;
      case BlockKind::kIdentity:
        dst.setIdentity();
        break;
      case BlockKind::kDiagonal:
        dst.diagonal() = b.diagonal;
        break;
      case BlockKind::kDense:
        dst = b.dense;
        break;
    }
    if (symmetric() && b.row != b.col) out.block(o_c, o_r, nc, nr) = dst.transpose();
  }
  return out;
}

Eigen::SparseMatrix<double> BlockSparseMatrix::ToSparse(bool upper_only) const {
  using Triplet = Eigen::Triplet<double>;
  std::vector<Triplet> t;
  t.reserve(static_cast<size_t>(StoredValues()) * (symmetric() && !upper_only ? 2 : 1));
  auto add = [&](Eigen::Index i, Eigen::Index j, double v) {
    if (v == 0.0) return;
    if (symmetric()) {
      if (upper_only) {
        if (i <= j) t.emplace_back(i, j, v);
      } else {
        t.emplace_back(i, j, v);
      }
    } else {
      t.emplace_back(i, j, v);
    }
  };
  for (const Block& b : blocks_) {
    const Eigen::Index o_r = partition_.offset(b.row), o_c = partition_.offset(b.col);
    const bool mirror = symmetric() && !upper_only && b.row != b.col;
    auto put = [&](Eigen::Index i, Eigen::Index j, double v) {
      add(o_r + i, o_c + j, v);
      if (mirror && v != 0.0) t.emplace_back(o_c + j, o_r + i, v);
    };
    switch (b.kind) {
      case BlockKind::kZero:
        break;
      case BlockKind::kIdentity:
        for (Eigen::Index i = 0; i < partition_.size(b.row); ++i) put(i, i, 1.0);
        break;
      case BlockKind::kDiagonal:
        for (Eigen::Index i = 0; i < b.diagonal.size(); ++i) put(i, i, b.diagonal(i));
        break;
      case BlockKind::kDense:
        for (Eigen::Index j = 0; j < b.dense.cols(); ++j)
          for (Eigen::Index i = 0; i < b.dense.rows(); ++i) put(i, j, b.dense(i, j));
        break;
    }
  }
  Eigen::SparseMatrix<double> S(rows(), cols());
  S.setFromTriplets(t.begin(), t.end());
  S.makeCompressed();
  return S;
}

void BlockSparseMatrix::Multiply(const Matrix& X, Matrix* Y) const {
  if (!Y) throw InputError("Multiply: Y must not be null");
  if (X.rows() != cols())
    throw InputError("Multiply: X has " + std::to_string(X.rows()) +
                                " rows, the matrix is " + std::to_string(rows()) + " x " +
                                std::to_string(cols()));
  if (Y == &X) throw InputError("Multiply: X and Y must not alias");
  if (Y->rows() != rows() || Y->cols() != X.cols()) Y->resize(rows(), X.cols());
  Y->setZero();
  const Eigen::Index k = X.cols();
  auto apply = [&](const Block& b, Eigen::Index r, Eigen::Index c, bool transposed) {
    const Eigen::Index o_r = partition_.offset(r), o_c = partition_.offset(c);
    const Eigen::Index nr = partition_.size(r), nc = partition_.size(c);
    auto dst = Y->middleRows(o_r, nr);
    const auto src = X.middleRows(o_c, nc);
    switch (b.kind) {
      case BlockKind::kZero:
        break;
      case BlockKind::kIdentity:
        dst += src;
        break;
      case BlockKind::kDiagonal:
        dst += b.diagonal.asDiagonal() * src;
        break;
      case BlockKind::kDense:
        if (transposed) {
          dst.noalias() += b.dense.transpose() * src;
        } else {
          dst.noalias() += b.dense * src;
        }
        break;
    }
    (void)k;
  };
  for (const Block& b : blocks_) {
    apply(b, b.row, b.col, false);
    if (symmetric() && b.row != b.col) apply(b, b.col, b.row, true);
  }
}

void BlockSparseMatrix::MultiplyTransposedRight(const Matrix& X, Matrix* Y) const {
  if (!Y) throw InputError("MultiplyTransposedRight: Y must not be null");
  if (X.cols() != cols())
    throw InputError("MultiplyTransposedRight: X has " + std::to_string(X.cols()) +
                                " columns, the matrix is " + std::to_string(rows()) + " x " +
                                std::to_string(cols()));
  if (Y == &X) throw InputError("MultiplyTransposedRight: X and Y must not alias");
  if (Y->rows() != X.rows() || Y->cols() != rows()) Y->resize(X.rows(), rows());
  Y->setZero();
  // (X M^T)(:, block r) = sum_c X(:, block c) M_rc^T.
  auto apply = [&](const Block& b, Eigen::Index r, Eigen::Index c, bool transposed) {
    const Eigen::Index o_r = partition_.offset(r), o_c = partition_.offset(c);
    const Eigen::Index nr = partition_.size(r), nc = partition_.size(c);
    auto dst = Y->middleCols(o_r, nr);
    const auto src = X.middleCols(o_c, nc);
    switch (b.kind) {
      case BlockKind::kZero:
        break;
      case BlockKind::kIdentity:
        dst += src;
        break;
      case BlockKind::kDiagonal:
        dst += src * b.diagonal.asDiagonal();
        break;
      case BlockKind::kDense:
        if (transposed) {
          dst.noalias() += src * b.dense;
        } else {
          dst.noalias() += src * b.dense.transpose();
        }
        break;
    }
  };
  for (const Block& b : blocks_) {
    apply(b, b.row, b.col, false);
    if (symmetric() && b.row != b.col) apply(b, b.col, b.row, true);
  }
}

Vector BlockSparseMatrix::operator*(const Vector& x) const {
  Matrix X = x;
  Matrix Y;
  Multiply(X, &Y);
  return Y.col(0);
}

long long BlockSparseMatrix::StoredValues() const {
  long long count = 0;
  for (const Block& b : blocks_) {
    if (b.kind == BlockKind::kDense) count += static_cast<long long>(b.dense.size());
    if (b.kind == BlockKind::kDiagonal) count += static_cast<long long>(b.diagonal.size());
  }
  return count;
}

bool BlockSparseMatrix::AllFinite() const {
  for (const Block& b : blocks_) {
    if (b.kind == BlockKind::kDense && !b.dense.allFinite()) return false;
    if (b.kind == BlockKind::kDiagonal && !b.diagonal.allFinite()) return false;
  }
  return true;
}

// ------------------------------------------------------------------------ DetectPartition

bool PartitionDetectionOptions::IsValid(std::string* error) const {
  if (hub_threshold >= 0) return true;
  if (error)
    *error = "hub_threshold must be >= 0 (0: max(8, n / 8)), got " + std::to_string(hub_threshold);
  return false;
}

BlockPartition DetectPartition(const Matrix& Phi, const PartitionDetectionOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("PartitionDetectionOptions: " + why);
  if (Phi.rows() != Phi.cols())
    throw InputError("DetectPartition: Phi must be square, but it is " +
                                std::to_string(Phi.rows()) + " x " + std::to_string(Phi.cols()));
  const Eigen::Index n = Phi.rows();
  if (n == 0) return BlockPartition();
  const Eigen::Index threshold =
      options.hub_threshold > 0 ? options.hub_threshold : std::max<Eigen::Index>(8, n / 8);
  // Rows only: a sensor state's column is full of navigation-row entries, which must not make
  // it a hub (every navigation state depends on it; it depends on nothing but itself).
  std::vector<Eigen::Index> row_nnz(static_cast<size_t>(n), 0);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i)
      if (i != j && Phi(i, j) != 0.0) ++row_nnz[static_cast<size_t>(i)];
  Eigen::Index m = 0;
  for (Eigen::Index i = 0; i < n; ++i)
    if (row_nnz[static_cast<size_t>(i)] > threshold) m = i + 1;
  std::vector<Eigen::Index> sizes;
  if (m > 0) sizes.push_back(m);
  if (m == n) return BlockPartition(std::move(sizes));
  // The trailing part's contiguous connected components (core/internal/graph.hpp).
  const std::vector<int> comps = internal::ContiguousComponents(Phi, m);
  if (options.merge_singletons) {
    Eigen::Index run = 0;
    for (Eigen::Index s : comps) {
      if (s == 1) {
        ++run;
        continue;
      }
      if (run > 0) sizes.push_back(run);
      run = 0;
      sizes.push_back(s);
    }
    if (run > 0) sizes.push_back(run);
  } else {
    sizes.insert(sizes.end(), comps.begin(), comps.end());
  }
  return BlockPartition(std::move(sizes));
}

}  // namespace covprop
