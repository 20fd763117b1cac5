#include <algorithm>
#include <complex>
#include <string>
#include <vector>

#include "common.hpp"
#include "lyap.hpp"

namespace covprop::cli {

// "eigenvalues 1 and -1 give l_i + l_j = 0" (at most four pairs, then a count).
std::string NoUniqueSolutionText(const LyapunovSummary& s) {
  if (s.offending_eigenvalues.empty()) {
    return "no unique solution" + (s.message.empty() ? std::string() : ": " + s.message);
  }
  std::string text = "no unique solution: eigenvalues ";
  const size_t shown = std::min<size_t>(s.offending_eigenvalues.size(), 4);
  for (size_t k = 0; k < shown; ++k) {
    const auto& [li, lj] = s.offending_eigenvalues[k];
    if (k) text += ", ";
    text += FormatComplex(li.real(), li.imag()) + " and " + FormatComplex(lj.real(), lj.imag());
  }
  if (s.offending_eigenvalues.size() > shown)
    text += " (and " + std::to_string(s.offending_eigenvalues.size() - shown) + " more pairs)";
  text += s.kind == EquationKind::kContinuous ? " give l_i + l_j = 0" : " give l_i l_j = 1";
  if (s.generalized) text += " (eigenvalues of the pencil (A, E))";
  return text;
}

namespace {

std::string OffendingJson(const LyapunovSummary& s) {
  // Each pair as [[re, im], [re, im]].
  std::string json = "[";
  for (size_t k = 0; k < s.offending_eigenvalues.size(); ++k) {
    if (k) json += ", ";
    json += JsonComplexArray({s.offending_eigenvalues[k].first, s.offending_eigenvalues[k].second});
  }
  json += "]";
  return json;
}

}  // namespace

std::string SummaryJson(const LyapunovSummary& s, const LyapArgs& args, int n, bool factor) {
  JsonObject json;
  json.Add("command", "lyap")
      .Add("n", n)
      .Add("kind", ToString(s.kind))
      .Add("method", ToString(s.method))
      .Add("requested_method", args.method)
      .Add("status", ToString(s.status))
      .Add("message", s.message)
      .Add("relative_residual", s.relative_residual)
      .Add("seconds", s.seconds)
      .Add("iterations", s.iterations)
      .Add("refinement_steps", s.refinement_steps)
      .Add("warnings", s.warnings)
      .Add("stable", s.stable)
      .Add("is_covariance", s.is_covariance)
      .Add("symmetric_q", s.symmetric_q)
      .Add("generalized", s.generalized)
      .Add("factor", factor)
      .Add("sep_estimate", s.sep_estimate)
      .Add("rcond_estimate", s.rcond_estimate)
      .AddRaw("offending_eigenvalues", OffendingJson(s));
  const std::string& out = factor ? args.factor_path : args.output;
  if (out.empty()) {
    json.AddNull("output");
  } else {
    json.Add("output", out);
  }
  return json.Str();
}

std::string LowRankJson(const LowRankSummary& s, const LyapArgs& args, const char* strategy) {
  JsonObject json;
  json.Add("command", "lyap")
      .Add("n", s.n)
      .Add("kind", ToString(s.kind))
      .Add("method", "lr-adi")
      .Add("requested_method", args.method)
      .Add("shift_strategy", strategy);
  AddLowRankSolve(&json, s, ToString(s.status));
  json.Add("residual_by_identity", s.residual_by_identity).Add("output", args.factor_path);
  return json.Str();
}

}  // namespace covprop::cli
