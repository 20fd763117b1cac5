#pragma once
/// \file
/// Steady state of a model: the limit of its covariance, \f$F P + P F^T + G Q_c G^T = 0\f$
/// (discrete models: \f$P = F P F^T + G Q_c G^T\f$), for the states that have one — the call
/// behind `covprop steady` (docs/model-files.md).
///
/// Which states have a steady state comes from covprop::PartialSteadyState (random walks,
/// ramps, random constants, Schuler and vertical-channel modes and the states they drive have
/// none); when every state has one, the dense solver (with refinement) gives the answer.

#include <string>
#include <vector>

#include "covprop/core/linear_model.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop {

/// Options of ModelSteadyState(); the defaults are what `covprop steady` uses.
struct ModelSteadyStateOptions {
  /// How many of the strongest correlations to report (>= 0).
  int top_correlations = 5;
  /// Threads of the partial solver: 0 = TBB's default, 1 = serial, k > 1 = at most k. The
  /// results do not depend on it.
  int num_threads = 0;

  /// True when the options are consistent; otherwise false and a one-line reason.
  bool IsValid(std::string* error) const;
};

/// Which solver produced ModelSteadyStateSummary::P.
enum class ModelSteadyStateMethod {
  kNone,              ///< nothing to solve (no states)
  kPartial,           ///< covprop::PartialSteadyState (block-triangular, the steady part)
  kDense,             ///< SolveLyapunov on the whole model (every state has a steady state)
};
/// "none", "block-triangular (partial)", "dense".
const char* ToString(ModelSteadyStateMethod method);
/// Parses a name as printed by ToString; false (and *method unchanged) on anything else.
bool FromString(const std::string& text, ModelSteadyStateMethod* method);

/// A correlation coefficient between two states of ModelSteadyStateSummary::P.
struct StateCorrelation {
  int a = 0, b = 0;  ///< positions in steady_states (a < b)
  double rho = 0.0;  ///< P_ab / sqrt(P_aa P_bb)
};

struct ModelSteadyStateSummary {
  /// kSuccess: every state has a steady state. kNoUniqueSolution: some have none (named in
  /// `message`; P is the steady part, possibly empty). kNumericalFailure, kNotApplicable: the
  /// partial solver's failure (message says why; nothing else is filled in).
  Status status = Status::kSuccess;
  std::string message;  ///< one line
  EquationKind kind = EquationKind::kContinuous;
  ModelSteadyStateMethod method = ModelSteadyStateMethod::kNone;
  LyapunovMethod dense_method = LyapunovMethod::kAuto;  ///< with kDense: the method that ran
  std::vector<int> steady_states;    ///< indices of the states with a steady state, ascending
  std::vector<int> unsteady_states;  ///< the others, ascending
  /// The steady-state covariance over steady_states (rows and columns in that order).
  Matrix P;
  Vector sigma;  ///< sqrt(max(P_kk, 0)), one per steady state
  /// The strongest |rho| among the steady states (|rho| > 1e-12), at most top_correlations,
  /// by decreasing |rho| (ties by position).
  std::vector<StateCorrelation> correlations;
  double relative_residual = 0.0;  ///< of the solver that gave P (docs/conventions.md)
  double seconds = 0.0;            ///< the dense solve (0 for the partial solution)
  std::vector<std::string> warnings;
  bool complete() const { return unsteady_states.empty(); }
};

/// Steady state of a model file's model (continuous or `time: discrete`). Throws
/// covprop::InputError for invalid options.
ModelSteadyStateSummary ModelSteadyState(const LoadedModel& model,
                                         const ModelSteadyStateOptions& options = {});
/// The same for a model given directly; kind kDiscrete reads it as x_{k+1} = F x_k + G w_k,
/// E[w_k w_k^T] = Qc. Throws covprop::InputError for an invalid model or options.
ModelSteadyStateSummary ModelSteadyState(const LinearModel& model, EquationKind kind,
                                         const ModelSteadyStateOptions& options = {});

/// The `top` strongest correlations |rho| > 1e-12 of a covariance P (as in the summary).
std::vector<StateCorrelation> StrongestCorrelations(const Matrix& P, int top);

}  // namespace covprop
