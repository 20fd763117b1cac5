#pragma once
/// \file
/// Inputs and structure of the block-triangular solver (internal, shared by its units): the
/// nonzero lists of a dense input and the checks made on them, the BTF structure from a
/// pattern, the flop estimate, option and size checks. docs/block-triangular.md.

#include <string>
#include <vector>

#include "covprop/core/internal/graph.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/block_triangular.hpp"

namespace covprop::internal {

/// Nonzeros of a dense matrix by columns, rows ascending. NaN counts as nonzero (NaN != 0), so
/// a finiteness check needs to look at the nonzeros only.
struct Nonzeros {
  SparsityPattern pattern;
  std::vector<double> val;  // one per entry of pattern.row
};

/// One pass over M, 16 entries at a time (ForEachNonzero).
void ScanNonzeros(const Eigen::Ref<const Matrix>& M, Nonzeros* z);

/// Throws RequireFinite's InputError for the first non-finite entry (column-major order).
void RequireFiniteNonzeros(const Nonzeros& z, const char* name);

/// Exact symmetry from the nonzeros: if every nonzero Q(r, c) equals Q(c, r), the nonzero set
/// is closed under transposition, so every zero is mirrored by a zero too.
bool IsSymmetricFromNonzeros(const Eigen::Ref<const Matrix>& Q, const Nonzeros& z);

/// The BTF structure of the pattern of A: its strongly connected components in
/// block-triangular order (core/internal/graph.hpp).
BlockStructure StructureFromPattern(const SparsityPattern& pattern);

/// EstimateBlockSolverFlops from the pattern of A.
double EstimateFlopsFromPattern(const BlockStructure& s, const SparsityPattern& pattern);

/// Throws InputError("A must be square (...)") for a non-square A.
void RequireSquare(const Matrix& A);
/// Throws InputError("BlockTriangularOptions: ...") for invalid options.
void RequireValid(const BlockTriangularOptions& options);
/// The relative tolerance of the pair tests: singularity_tolerance, or 64 n eps.
double PairTolerance(const BlockTriangularOptions& options, int n);

}  // namespace covprop::internal
