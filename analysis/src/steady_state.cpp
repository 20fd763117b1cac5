/// \file
/// ModelSteadyState (covprop/analysis/steady_state.hpp): the partial steady state of a model,
/// replaced by the dense solution when every state has one.

#include "covprop/analysis/steady_state.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/solvers/block_triangular.hpp"

namespace covprop {
namespace {

// "no steady state: 3 of 9 states have none: a, b, c (the stable part was solved)", at most
// 12 names.
std::string UnsteadyMessage(const std::vector<std::string>& names, size_t n, bool any_steady) {
  std::string list;
  const size_t shown = std::min<size_t>(names.size(), 12);
  for (size_t k = 0; k < shown; ++k) list += (k ? ", " : "") + names[k];
  if (names.size() > shown) list += " and " + std::to_string(names.size() - shown) + " more";
  return "no steady state: " + std::to_string(names.size()) + " of " + std::to_string(n) +
         " states have none: " + list + (any_steady ? " (the stable part was solved)" : "");
}

}  // namespace

bool ModelSteadyStateOptions::IsValid(std::string* error) const {
  std::string why;
  if (top_correlations < 0) why = "top_correlations must be >= 0";
  else if (num_threads < 0) why = "num_threads must be >= 0";
  if (why.empty()) return true;
  if (error) *error = why;
  return false;
}

const char* ToString(ModelSteadyStateMethod method) {
  switch (method) {
    case ModelSteadyStateMethod::kPartial: return "block-triangular (partial)";
    case ModelSteadyStateMethod::kDense: return "dense";
    case ModelSteadyStateMethod::kNone: break;
  }
  return "none";
}

bool FromString(const std::string& text, ModelSteadyStateMethod* method) {
  for (auto m : {ModelSteadyStateMethod::kNone, ModelSteadyStateMethod::kPartial,
                 ModelSteadyStateMethod::kDense})
    if (text == ToString(m)) {
      *method = m;
      return true;
    }
  return false;
}

std::vector<StateCorrelation> StrongestCorrelations(const Matrix& P, int top) {
  std::vector<StateCorrelation> c;
  const Eigen::Index k = P.rows();
  for (Eigen::Index i = 0; i < k; ++i)
    for (Eigen::Index j = i + 1; j < k; ++j) {
      const double s = std::sqrt(std::max(P(i, i), 0.0) * std::max(P(j, j), 0.0));
      if (s > 0.0 && std::abs(P(i, j)) > 1e-12 * s)
        c.push_back({static_cast<int>(i), static_cast<int>(j), P(i, j) / s});
    }
  std::sort(c.begin(), c.end(), [](const StateCorrelation& x, const StateCorrelation& y) {
    return std::abs(x.rho) > std::abs(y.rho) ||
           (std::abs(x.rho) == std::abs(y.rho) && (x.a < y.a || (x.a == y.a && x.b < y.b)));
  });
  if (static_cast<int>(c.size()) > top) c.resize(static_cast<size_t>(std::max(top, 0)));
  return c;
}

ModelSteadyStateSummary ModelSteadyState(const LinearModel& model, EquationKind kind,
                                         const ModelSteadyStateOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("ModelSteadyStateOptions: " + why);
  model.Validate();
  ModelSteadyStateSummary s;
  s.kind = kind;
  const Eigen::Index n = model.num_states();
  if (n == 0) return s;
  Matrix Q = model.G * model.Qc * model.G.transpose();
  Q = (0.5 * (Q + Q.transpose())).eval();

  BlockTriangularOptions bopt;
  bopt.num_threads = options.num_threads;
  const PartialSteadyStateSummary part = PartialSteadyState(kind, model.F, Q, bopt);
  if (part.status != Status::kSuccess) {
    s.status = part.status;
    s.message = part.message;
    return s;
  }
  // Its note on the unsteady count would repeat the message.
  for (const std::string& w : part.warnings)
    if (w.find("no steady state") == std::string::npos) s.warnings.push_back(w);
  s.steady_states = part.steady_states;
  s.unsteady_states = part.unsteady_states;
  s.P = part.P_steady;
  s.relative_residual = part.relative_residual;
  s.method = ModelSteadyStateMethod::kPartial;
  if (part.complete()) {
    // Every mode is stable: the dense solver (with refinement) gives the reference answer.
    Matrix Pf;
    const LyapunovSummary d = SolveLyapunov(kind, model.F, Q, &Pf);
    if (d.status == Status::kSuccess) {
      s.P = Pf;
      s.relative_residual = d.relative_residual;
      s.seconds = d.seconds;
      s.method = ModelSteadyStateMethod::kDense;
      s.dense_method = d.method;
      s.warnings.insert(s.warnings.end(), d.warnings.begin(), d.warnings.end());
    }
  }
  s.sigma = s.P.diagonal().cwiseMax(0.0).cwiseSqrt();
  s.correlations = StrongestCorrelations(s.P, options.top_correlations);
  if (!s.unsteady_states.empty()) {
    const auto& names = model.states.names();
    std::vector<std::string> unsteady;
    for (int i : s.unsteady_states)
      unsteady.push_back(model.states.size() == n ? names[static_cast<size_t>(i)]
                                                  : std::string("x").append(std::to_string(i)));
    s.status = Status::kNoUniqueSolution;
    s.message = UnsteadyMessage(unsteady, static_cast<size_t>(n), !s.steady_states.empty());
  }
  return s;
}

ModelSteadyStateSummary ModelSteadyState(const LoadedModel& model,
                                         const ModelSteadyStateOptions& options) {
  return ModelSteadyState(model.model, model.discrete ? EquationKind::kDiscrete
                                                      : EquationKind::kContinuous,
                          options);
}

}  // namespace covprop
