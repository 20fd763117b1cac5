#pragma once
/// \file
/// Matrix Market reader and writer (the file format of SuiteSparse, Eigen's MarketIO and
/// `scipy.io.mmread`).
///
/// Accepted: `%%MatrixMarket matrix coordinate|array real|integer|double general|symmetric`
/// (keywords case-insensitive), `%` comment lines and blank lines after the banner and among
/// the data, LF or CRLF line endings, any spaces or tabs between and after fields.
///
/// - `coordinate`: a size line `rows cols nnz`, then exactly `nnz` lines `i j value` with
///   1-based indices. Duplicate entries are summed (as SuiteSparse and scipy do), so
///   `(i,j,a)` and `(i,j,b)` give `M(i,j) = a + b`. For `symmetric`, only entries on or below
///   the diagonal (`i >= j`) may appear; each off-diagonal entry sets both `M(i,j)` and `M(j,i)`.
/// - `array`: a size line `rows cols`, then the values one per line in column-major order
///   (`rows*cols` values). For `symmetric` the file holds the lower triangle column by column,
///   `M(j,j), M(j+1,j), ..., M(n-1,j)` for `j = 0..n-1`, i.e. `n(n+1)/2` values, mirrored on
///   reading.
///
/// Refused, with an InputError whose `what()` is one line `file:line: problem`: a missing or
/// malformed banner, the `complex` and `pattern` fields, `hermitian` and `skew-symmetric`
/// storage, any unknown keyword, a malformed size line (non-integers, negatives, extra tokens,
/// overflow, a dimension above the limits), a non-square symmetric matrix, a malformed number,
/// a non-finite entry (NaN, Inf in any spelling, or a value overflowing a double such as
/// `1e999`; values underflowing to zero are read as zero), an index out of range, an entry
/// above the diagonal in symmetric coordinate storage, too few or too many entries, and
/// unreadable, directory or empty files.
///
/// Memory is never sized from the header alone: reading reserves at most a small capped
/// amount and grows with the data actually present; the dense result is allocated only after
/// all entries were read and counted, and only when `rows*cols <= max_dense_entries`.

#include <Eigen/SparseCore>
#include <iosfwd>
#include <string>

#include "covprop/core/error.hpp"
#include "covprop/core/types.hpp"

namespace covprop {

/// Limits that protect readers from absurd headers. Exceeding one is an InputError naming the
/// size line.
struct MatrixMarketLimits {
  /// Most `rows*cols` allowed for a dense result (default 2^28: 2 GiB of doubles).
  long long max_dense_entries = 1LL << 28;
  /// Any `rows` or `cols` above this is refused (default 2^31).
  long long max_dimension = 1LL << 31;
  /// Most `rows` or `cols` allowed for a sparse result (default 2^24 = 16,777,216). Assembling
  /// a CSC matrix costs a few 4-byte index arrays of length rows or cols even when it has no
  /// entries, so this bounds what a header with few entries can make ReadMatrixMarketSparse
  /// allocate (about 256 MiB at the default). Sparse results are also limited to Eigen's `int`
  /// index range.
  long long max_sparse_dimension = 1LL << 24;
};

/// Reads a Matrix Market file (coordinate or array, general or symmetric) into a dense
/// matrix. Throws InputError naming `path`, the 1-based line and the problem.
Matrix ReadMatrixMarket(const std::string& path, const MatrixMarketLimits& limits = {});

/// Reads Matrix Market text from a stream; `name` is used as the file name in errors.
Matrix ReadMatrixMarket(std::istream& in, const std::string& name,
                        const MatrixMarketLimits& limits = {});

/// Reads a Matrix Market file into a compressed column-major sparse matrix (for large sparse
/// models). Accepts `array` files too, keeping only their nonzero values; explicit zeros of a
/// `coordinate` file are kept as stored entries. Duplicates are summed, symmetric storage is
/// mirrored. Throws InputError as ReadMatrixMarket does.
Eigen::SparseMatrix<double> ReadMatrixMarketSparse(const std::string& path,
                                                   const MatrixMarketLimits& limits = {});

/// Stream form of ReadMatrixMarketSparse; `name` is used as the file name in errors.
Eigen::SparseMatrix<double> ReadMatrixMarketSparse(std::istream& in, const std::string& name,
                                                   const MatrixMarketLimits& limits = {});

/// Writes `M` to `path` as `%%MatrixMarket matrix array real general` (see the stream form).
/// Atomic: the text goes to a new temporary file in the same directory, which is flushed to
/// disk and then renamed over `path`, so readers see either the old file or the complete new
/// one, never a partial file. Throws InputError naming `path` if it cannot be written; no
/// temporary file is left behind either way.
void WriteMatrixMarket(const std::string& path, const Matrix& M);

/// Writes `M` as `%%MatrixMarket matrix array real general`: the size line `rows cols`, then
/// one value per line in column-major order with 17 significant digits, which reproduces every
/// finite double exactly when read back (negative zero and subnormals included). Non-finite
/// values are written as `nan`/`inf`/`-inf` (the readers refuse them). Throws InputError if
/// the stream fails.
void WriteMatrixMarket(std::ostream& out, const Matrix& M);

}  // namespace covprop
