#pragma once
/// \file
/// Structure-exploiting steady-state covariance for block-triangular (after permutation)
/// dynamics, and the partial steady state of models whose unstable parts are decoupled.
///
/// The state is permuted symmetrically, \f$\tilde A = \Pi A \Pi^T\f$, so that \f$\tilde A\f$ is
/// block upper triangular with irreducible diagonal blocks (the strongly connected components
/// of the graph of A, in SuiteSparse BTF's order). Then block \f$(i,j)\f$, \f$i \le j\f$, of
/// \f$\tilde P = \Pi P \Pi^T\f$ satisfies
///
///   continuous (\f$F P + P F^T + Q = 0\f$):
///   \f$A_{ii} P_{ij} + P_{ij} A_{jj}^T = -\bigl(Q_{ij} + \sum_{k>i} A_{ik} P_{kj}
///       + \sum_{l>j} P_{il} A_{jl}^T\bigr)\f$ (a Sylvester equation),
///
///   discrete (\f$P = A P A^T + Q\f$):
///   \f$A_{ii} P_{ij} A_{jj}^T - P_{ij} = -\bigl(Q_{ij} + \sum_{(k,l) \ne (i,j),\,k \ge i,\,
///       l \ge j} A_{ik} P_{kl} A_{jl}^T\bigr)\f$ (a Stein–Sylvester equation),
///
/// solved by block back-substitution from the last block up, each diagonal block in its own
/// real Schur basis (scalar pairs in closed form). Blocks of P with no forcing (zero Q
/// coupling and no path from a forced block) are exactly zero and cost nothing: the solver
/// reads each dense input once for its nonzeros and then visits only the structurally nonzero
/// block pairs, serially, every block summed in a fixed order. The full solve and
/// PartialSteadyState run the same block back-substitution (the partial steady state leaves
/// out the blocks without a steady state). Math and the rules below:
/// docs/block-triangular.md.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "covprop/core/types.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop {

/// Options of the block-triangular solver.
struct BlockTriangularOptions {
  /// Relative tolerance of the uniqueness / stability test of a pair of diagonal blocks, as in
  /// LyapunovOptions::singularity_tolerance; 0 means the default 64 n eps.
  double singularity_tolerance = 0.0;
  /// Worker threads: 0 = TBB's default (all cores), 1 = serial, k > 1 = at most k. The block
  /// back-substitution is serial, so this field is only validated (docs/block-triangular.md).
  int num_threads = 0;
  /// Compute LyapunovSummary::relative_residual. The full solve forms it from the nonzero
  /// blocks of P (fresh products, every one checked to fall inside the block pattern, so it
  /// is the whole residual); the partial steady state exploits the sparsity of A (about
  /// 2 nnz(A) n flops). Off: the residual is reported as NaN.
  bool compute_residual = true;

  /// True when the options are consistent; otherwise false and a one-line reason.
  bool IsValid(std::string* error) const;
};

/// Symmetric block upper triangular permutation of a square matrix.
struct BlockStructure {
  int n = 0;
  /// permutation[k] = original index of the state in position k of the permuted order.
  std::vector<int> permutation;
  /// Block b occupies permuted positions block_start[b] .. block_start[b+1]-1
  /// (size num_blocks()+1). Block b is driven only by blocks c >= b.
  std::vector<int> block_start;
  /// block_of_state[s] = block of original state s.
  std::vector<int> block_of_state;

  int num_blocks() const { return static_cast<int>(block_start.size()) - 1; }
  int BlockSize(int b) const { return block_start[b + 1] - block_start[b]; }
  /// Largest diagonal block.
  int MaxBlockSize() const;
};

/// Finds the blocks: the strongly connected components of the graph with an edge c -> r for
/// every exactly nonzero A(r,c), r != c (Tarjan's search; the same permutation and blocks as
/// SuiteSparse BTF's btf_strongcomp). Throws covprop::InputError when A is not square.
BlockStructure AnalyzeBlockStructure(const Matrix& A);
/// The same, and EstimateBlockSolverFlops for it, from one scan of A.
BlockStructure AnalyzeBlockStructure(const Matrix& A, double* estimated_flops);

/// Eigenvalues of A from the real Schur forms of its diagonal blocks (in block order:
/// eigenvalues->segment(block_start[b], size) belongs to block b). False and a one-line error
/// when a Schur decomposition fails.
bool BlockEigenvalues(const Matrix& A, const BlockStructure& structure, ComplexVector* eigenvalues,
                      std::string* error);

/// PSD test of a symmetric Q that exploits its sparsity: Q + delta I is positive definite iff
/// every principal block of a connected component of Q's graph is, so each component gets its
/// own (shifted) Cholesky factorization (a diagonal Q costs one O(n^2) scan for its nonzeros).
/// delta < 0 means the solvers' rounding-level default 64 n eps ||Q||_1. Throws
/// covprop::InputError when Q is not square.
bool IsPositiveSemidefiniteByComponents(const Matrix& Q, double delta = -1.0);

/// Estimated flops of the block solver for this structure against dense Bartels–Stewart
/// (about 25 n^3); the `auto` rule of LyapunovSolver uses it (docs/block-triangular.md).
double EstimateBlockSolverFlops(const BlockStructure& structure, const Matrix& A);

/// Solves the full equation by block back-substitution (same equation and conventions as
/// SolveLyapunov; P is the unique solution, stable or not). Q must be symmetric.
/// Returns a LyapunovSummary with method kBlockTriangular; status kNoUniqueSolution (pairs in
/// offending_eigenvalues) when some l_i + l_j ~ 0 (l_i l_j ~ 1), kNotApplicable for a
/// non-symmetric Q. Dimension mismatches and non-finite input throw covprop::InputError.
/// If structure is given it is used (it must come from AnalyzeBlockStructure(A)).
LyapunovSummary SolveLyapunovBlockTriangular(EquationKind kind, const Matrix& A,
                                             const Matrix& Q, Matrix* P,
                                             const BlockTriangularOptions& options = {},
                                             const BlockStructure* structure = nullptr);

/// The block-triangular solver with the analysis of A kept (Eigen-style compute, then solve):
/// compute() scans A once, finds or checks the block structure, computes the real Schur forms
/// of the diagonal blocks, the spectrum, stability and uniqueness; each solve() then scans Q
/// once and back-substitutes. SolveLyapunovBlockTriangular is one compute() and one solve().
/// LyapunovSolver (method auto / block-triangular) keeps one, so `covprop lyap` analyzes A once.
class BlockTriangularSolver {
 public:
  BlockTriangularSolver();
  ~BlockTriangularSolver();
  BlockTriangularSolver(BlockTriangularSolver&&) noexcept;
  BlockTriangularSolver& operator=(BlockTriangularSolver&&) noexcept;

  /// Analyzes A (see the class comment). The returned summary (also analysis()) has status
  /// kSuccess, kNumericalFailure (a Schur decomposition failed) or kNoUniqueSolution (pairs
  /// in offending_eigenvalues). Non-square or non-finite A, invalid options, or a structure
  /// that does not belong to A throw covprop::InputError.
  const LyapunovSummary& compute(EquationKind kind, const Matrix& A,
                                 const BlockTriangularOptions& options = {},
                                 const BlockStructure* structure = nullptr);
  /// compute() in two halves (as Eigen's sparse solvers: analyzePattern, then factorize), for
  /// a caller that decides from the structure whether to go on: analyzePattern() scans A once
  /// (kept) and returns its block structure, with EstimateBlockSolverFlops when asked;
  /// factorize() is the rest of compute() on that scan. Throws as compute().
  const BlockStructure& analyzePattern(const Matrix& A, double* estimated_flops = nullptr);
  const LyapunovSummary& factorize(EquationKind kind, const BlockTriangularOptions& options = {});
  /// Summary of the last compute().
  const LyapunovSummary& analysis() const;
  /// Solves for P with right-hand side Q (symmetric; kNotApplicable otherwise). Returns the
  /// analysis' status when compute() did not succeed. Throws std::logic_error before
  /// compute(), covprop::InputError for a Q of the wrong size or with non-finite entries.
  LyapunovSummary solve(const Eigen::Ref<const Matrix>& Q, Matrix* P);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Result of PartialSteadyState.
struct PartialSteadyStateSummary {
  /// kSuccess whenever the analysis ran (even if no state has a steady state);
  /// kNumericalFailure on a failed Schur decomposition or non-finite intermediate;
  /// kNotApplicable for a non-symmetric Q.
  Status status = Status::kSuccess;
  std::string message;
  /// Original indices (ascending) of the states whose variance has a steady state.
  std::vector<int> steady_states;
  /// Original indices (ascending) of the states without one (the complement).
  std::vector<int> unsteady_states;
  /// The steady-state covariance restricted to steady_states (rows/columns in that order):
  /// P_steady(a, b) = P(steady_states[a], steady_states[b]).
  Matrix P_steady;
  /// n x n in the original order: every entry that has a steady state (all of
  /// steady_states x steady_states, plus determined cross-covariances such as P12 in seed
  /// Example 4.8), quiet NaN where the entry has none.
  Matrix P;
  /// determined(r, c) == true iff P(r, c) has a steady state (symmetric).
  Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic> determined;
  /// Relative residual of the equations restricted to the determined entries:
  /// ||R restricted||_F / (norm terms of docs/conventions.md restricted to those entries).
  double relative_residual = 0.0;
  /// Eigenvalues of A, in the original order of the diagonal blocks' states.
  ComplexVector eigenvalues;
  BlockStructure structure;
  std::vector<std::string> warnings;
  /// true when every state has a steady state (P is then the full steady-state solution).
  bool complete() const { return unsteady_states.empty(); }
};

/// Partial steady state of \f$\dot x = F x + w\f$ (continuous, \f$E[w w^T] = Q \delta\f$) or
/// \f$x_k = A x_{k-1} + w_{k-1}\f$ (discrete, \f$E[w w^T] = Q\f$): which entries of
/// \f$P(t)\f$ converge, for every initial covariance, to a limit, and that limit.
///
/// Rule (structural, on the BTF blocks; i <= j):
///   block P_ij has a steady state iff
///   (a) the pair operator is stable: Re(l_a + l_b) < 0 (continuous) or |l_a l_b| < 1
///       (discrete) for all eigenvalues l_a of A_ii and l_b of A_jj (with the relative margin
///       singularity_tolerance), and
///   (b) every block of P that enters its forcing with a nonzero coefficient has one
///       (continuous: P_kj with A_ik != 0, k > i, and P_il with A_jl != 0, l > j; discrete:
///       P_kl with A_ik != 0, A_jl != 0, (k,l) != (i,j)).
/// A state has a steady state iff its diagonal block P_ii has one. All of
/// steady_states x steady_states is then determined. Cross blocks between a steady and an
/// unsteady state may be determined too (Example 4.8: P12 with x1 at eigenvalue -1 driven by
/// the stable x2). The determined blocks are solved exactly as in SolveLyapunovBlockTriangular.
/// Q must be symmetric (PSD for a covariance). Dimension mismatches and non-finite input
/// throw covprop::InputError.
PartialSteadyStateSummary PartialSteadyState(EquationKind kind, const Matrix& A,
                                            const Matrix& Q,
                                            const BlockTriangularOptions& options = {});

}  // namespace covprop
