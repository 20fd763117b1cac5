// Partial steady state: the block back-substitution with the undetermined block pairs left
// out. The rule is in docs/block-triangular.md#partial-steady-state.
#include <limits>
#include <string>

#include "covprop/core/error.hpp"
#include "covprop/core/internal/validation.hpp"
#include "covprop/solvers/block_triangular.hpp"
#include "covprop/solvers/internal/block_triangular_structure.hpp"
#include "covprop/solvers/internal/block_triangular_substitution.hpp"

namespace covprop {

using Eigen::Index;

PartialSteadyStateSummary PartialSteadyState(EquationKind kind, const Matrix& A, const Matrix& Q,
                                            const BlockTriangularOptions& options) {
  internal::RequireValid(options);
  internal::RequireSquare(A);
  if (Q.rows() != A.rows() || Q.cols() != A.cols())
    throw InputError("Q must be " + std::to_string(A.rows()) + " x " +
                     std::to_string(A.rows()) + " (it is " + SizeText(Q) + ")");
  RequireFinite(A, "A");
  RequireFinite(Q, "Q");
  PartialSteadyStateSummary res;
  const int n = static_cast<int>(A.rows());
  if (!IsExactlySymmetric(Q)) {
    res.status = Status::kNotApplicable;
    res.message = "the partial steady state needs a symmetric Q";
    return res;
  }
  auto fail = [&](const std::string& error) {
    res.status = Status::kNumericalFailure;
    res.message = error;
    return res;
  };
  internal::Nonzeros a_nz, q_nz;
  internal::ScanNonzeros(A, &a_nz);
  internal::ScanNonzeros(Q, &q_nz);
  res.structure = internal::StructureFromPattern(a_nz.pattern);
  const BlockStructure& s = res.structure;
  internal::BlockBackSubstitution core(kind, a_nz, s);
  std::string error;
  if (!core.Analyze(&error)) return fail(error);
  res.eigenvalues = core.eigenvalues();
  core.MarkUndetermined(internal::PairTolerance(options, n));
  // P: the determined pairs (zero where structurally zero), NaN marks the others below.
  if (!core.Solve(Q, q_nz, &res.P, &error)) return fail(error);
  res.determined.resize(n, n);
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < n; ++r)
      res.determined(r, c) = core.Determined(s.block_of_state[r], s.block_of_state[c]);
  for (int st = 0; st < n; ++st) {
    const int b = s.block_of_state[st];
    (core.Determined(b, b) ? res.steady_states : res.unsteady_states).push_back(st);
  }
  if (options.compute_residual)
    res.relative_residual =
        internal::MaskedSparseResidual(kind, A, a_nz.pattern, Q, res.P, res.determined);
  else
    res.relative_residual = std::numeric_limits<double>::quiet_NaN();
  res.P = res.determined.select(res.P.array(), std::numeric_limits<double>::quiet_NaN()).matrix();
  const Index ns = static_cast<Index>(res.steady_states.size());
  res.P_steady.resize(ns, ns);
  for (Index c = 0; c < ns; ++c)
    for (Index r = 0; r < ns; ++r)
      res.P_steady(r, c) = res.P(res.steady_states[r], res.steady_states[c]);
  if (!res.unsteady_states.empty())
    res.warnings.push_back(std::to_string(res.unsteady_states.size()) + " of " +
                           std::to_string(n) + " states have no steady state");
  res.status = Status::kSuccess;
  return res;
}

}  // namespace covprop
