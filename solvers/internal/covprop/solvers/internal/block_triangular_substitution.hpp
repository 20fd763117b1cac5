#pragma once
/// \file
/// The block back-substitution (internal): the one block kernel of the block-triangular
/// solver, used by BlockTriangularSolver (hence SolveLyapunovBlockTriangular and
/// LyapunovSolver) and by PartialSteadyState. It works on the nonzeros only: compact blocks of
/// A, a work-list closure for the structurally nonzero block pairs of P, compact storage of
/// those pairs, back-substitution in "push" form. Serial; every sum in a fixed order.
/// docs/block-triangular.md ("Full solve", "Partial steady state").

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/SparseCore>

#include "covprop/core/types.hpp"
#include "covprop/solvers/block_triangular.hpp"
#include "covprop/solvers/internal/block_triangular_structure.hpp"

namespace covprop::internal {

class BlockBackSubstitution {
 public:
  /// a_nz and s must outlive the object (it keeps references).
  BlockBackSubstitution(EquationKind kind, const Nonzeros& a_nz, const BlockStructure& s)
      : kind_(kind), a_nz_(a_nz), s_(s), K_(s.num_blocks()) {}

  /// Diagonal blocks, their Schur forms and the coupling blocks. False and a message on a
  /// Schur failure; throws covprop::InputError when A is not block upper triangular in s.
  bool Analyze(std::string* error);
  /// Eigenvalues in block order (after Analyze).
  const ComplexVector& eigenvalues() const { return eigenvalues_; }

  /// Partial steady state (after Analyze): marks the block pairs without a steady state, the
  /// closure of the pairs with an unstable pair operator (relative margin tau) under "drives"
  /// (docs/block-triangular.md#partial-steady-state). Solve then leaves them out (zero in P).
  void MarkUndetermined(double tau);
  /// After MarkUndetermined: true iff block pair (i, j) has a steady state.
  bool Determined(int i, int j) const {
    return undetermined_.empty() || !undetermined_[static_cast<std::size_t>(i) * K_ + j];
  }

  /// Structural closure, numeric back-substitution, P in the original order (zero outside
  /// the structurally nonzero, determined pairs). False and a message on a non-finite block.
  bool Solve(const Eigen::Ref<const Matrix>& Q, const Nonzeros& q_nz, Matrix* P, std::string* error);
  /// Number of structurally nonzero block pairs i <= j (after Solve).
  int num_pairs() const { return static_cast<int>(pair_i_.size()); }
  /// Contract relative residual of the computed P (after a full Solve), from its nonzero
  /// blocks with fresh products (nothing from the solve is reused but P). False when a
  /// product lands outside the block pattern (then the caller computes it the sparse way).
  bool Residual(const Eigen::Ref<const Matrix>& Q, const Nonzeros& q_nz, double* residual);

 private:
  bool Continuous() const { return kind_ == EquationKind::kContinuous; }
  int Start(int b) const { return s_.block_start[b]; }
  int Size(int b) const { return s_.block_start[b + 1] - s_.block_start[b]; }
  // Block of P for the entry e of some partners list, as the block whose rows belong to
  // block `rows` (one of the pair's two blocks): P_{rows,other} = op(data) with leading
  // dimension ld (transposed when the pair is stored the other way round).
  struct View {
    const double* data;
    int ld;
    bool t;
  };
  View PView(int e, int rows) const {
    const int p = partner_pair_[e];
    const double* d = values_.data() + pair_offset_[p];
    return pair_i_[p] == rows ? View{d, Size(rows), false} : View{d, Size(pair_i_[p]), true};
  }
  void Closure(const Nonzeros& q_nz);
  void SolvePair(int i, int j, double* C, double* work) const;

  EquationKind kind_;
  const Nonzeros& a_nz_;
  const BlockStructure& s_;
  int K_;
  std::vector<int> pos_;  // permuted position of every original state
  // Diagonal blocks: A_ii, and for blocks of size >= 2 its Schur form A_ii = U T U^T.
  std::vector<std::size_t> diag_offset_;
  std::vector<double> diag_A_, diag_T_, diag_U_;
  ComplexVector eigenvalues_;
  // Coupling blocks A_ik (k in D(i)) in CSR by i, ascending k.
  std::vector<int> couple_start_, couple_block_;
  std::vector<std::size_t> couple_offset_;
  std::vector<double> couple_A_;
  // U(k) = blocks i < k with A_ik != 0 (ascending), in CSR by k, with the entry of A_ik in
  // the coupling lists.
  std::vector<int> driven_start_, driven_block_, driven_entry_;
  // Partial steady state: undetermined_[i K + j] (symmetric); empty = every pair determined.
  std::vector<char> undetermined_;
  // Nonzero pairs i <= j (index p) and their storage; partners(b) in CSR by b, ascending.
  std::vector<int> pair_i_, pair_j_;
  std::vector<std::size_t> pair_offset_;
  std::vector<double> values_;
  std::vector<int> partner_start_, partner_block_, partner_pair_;
  // Entries of pair p = (i, j): of i in partners(j) and of j in partners(i).
  std::vector<int> pair_entry_ij_, pair_entry_ji_;
  // One block per entry of partners(j): discrete V_kj = sum_{l in D(j) + {j}} P_kl A_jl^T
  // (V'_kj while column j is being solved); continuous V'_kj = sum_{l in D(j)} P_kl A_jl^T.
  std::vector<std::size_t> v_offset_;
  std::vector<double> v_values_;
};

/// A (dense) on its pattern as an Eigen sparse matrix.
Eigen::SparseMatrix<double> SparseOf(const Matrix& A, const SparsityPattern& pattern);

/// Relative residual (docs/conventions.md#relative-residuals) of P with the sparse A = S.
double SparseResidual(EquationKind kind, const Eigen::SparseMatrix<double>& S,
                      const Eigen::Ref<const Matrix>& Q, const Matrix& P);

/// The same restricted to the entries of mask (R, P and Q; A to the states they involve), for
/// the partial steady state; P must be zero outside the mask.
double MaskedSparseResidual(EquationKind kind, const Matrix& A, const SparsityPattern& pattern,
                            const Matrix& Q, const Matrix& P,
                            const Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic>& mask);

}  // namespace covprop::internal
