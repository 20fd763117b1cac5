/// \file
/// `covprop steady MODEL.yaml [--json] [-o P.mtx] [--top K] [--no-updates]`: the steady-state
/// covariance of a YAML model, F P + P F' + G Qc G' = 0 (discrete models: P = F P F' + G Qd G'):
/// sigma per state and the strongest correlations. A model with measurements gives instead the
/// steady filter covariance at their common period (covprop::FilterSteadyState, discrete
/// Riccati): the predicted and the updated sigma per state; --no-updates ignores them. Where
/// some modes have no steady state (random walks, ramps, random constants, Schuler and
/// vertical-channel modes) it exits 3 naming those STATES, and prints the steady part that
/// still exists. The computation is one library call,
/// covprop::ModelSteadyState (covprop/analysis/steady_state.hpp); this file prints it.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "common.hpp"
#include "covprop/analysis/filter_steady_state.hpp"
#include "covprop/analysis/steady_state.hpp"
#include "covprop/models/model_file.hpp"

namespace covprop::cli {
namespace {

struct SteadyArgs {
  std::string path;
  std::string out;
  int top = 5;
  bool json = false;
  bool no_updates = false;
};

std::string Fmt(double x, int digits = 6) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, x);
  return buf;
}

// The model's measurements every common period: the discrete filter's steady state, the
// predicted (just before an update) and the updated sigma per state.
int RunFilterSteady(const SteadyArgs& args, const LoadedModel& m) {
  const PeriodicMeasurements pm =
      CallRejectingBadInput([&] { return PeriodicModelMeasurements(m); });
  FilterSteadyStateOptions options;
  options.dt = pm.period;
  options.continuous = false;
  const FilterSteadyStateSummary s =
      CallRejectingBadInput([&] { return FilterSteadyState(m, pm.set, options); });
  const FilterSteadyStateResult& d = s.discrete;
  if (s.status != Status::kSuccess && s.status != Status::kNoUniqueSolution) {
    PrintError("steady-state filter failed: " + s.message);
    return kExitFailure;
  }
  const Eigen::Index n = m.num_states();
  const auto& names = s.state_names;
  std::vector<std::string> unsteady_names;
  for (int i : d.unsteady_states) unsteady_names.push_back(names[static_cast<size_t>(i)]);
  std::vector<std::string> warnings = pm.warnings;
  warnings.insert(warnings.end(), s.warnings.begin(), s.warnings.end());
  if (!args.out.empty() && !d.steady_states.empty()) WriteMatrixOrStdout(args.out, d.P_prior);
  // Exit 3 keeps stderr to its one error line: the warnings then go to the JSON or stdout.
  const bool complete = d.unsteady_states.empty();
  if (complete) PrintWarnings(warnings);
  if (!complete && !args.json)
    for (const std::string& w : warnings) std::cout << "warning: " << w << "\n";
  const std::string method = ToString(d.riccati.method);
  if (args.json) {
    std::string states = "[";
    for (size_t k = 0; k < d.steady_states.size(); ++k) {
      const size_t i = static_cast<size_t>(d.steady_states[k]);
      const Eigen::Index kk = static_cast<Eigen::Index>(k);
      states += std::string(k ? ", " : "") + "{\"name\": \"" + JsonEscape(names[i]) +
                "\", \"sigma_predicted\": " + JsonObject::Number(d.sigma_prior(kk)) +
                ", \"sigma_updated\": " + JsonObject::Number(d.sigma_posterior(kk)) +
                ", \"units\": \"" + JsonEscape(m.state_units[i]) + "\"}";
    }
    JsonObject json;
    json.Add("command", "steady")
        .Add("model", m.name)
        .Add("n", static_cast<long long>(n))
        .Add("kind", "filter")
        .Add("method", method)
        .Add("complete", d.unsteady_states.empty())
        .Add("relative_residual", d.riccati.relative_residual)
        .Add("seconds", s.seconds)
        .Add("iterations", d.riccati.iterations)
        .Add("period", pm.period)
        .Add("measurements", pm.measurement_names)
        .Add("num_steady", static_cast<long long>(d.steady_states.size()))
        .AddRaw("states", states + "]")
        .Add("unsteady_states", unsteady_names)
        .Add("output", args.out)
        .Add("warnings", warnings);
    std::cout << json.Str();
  } else {
    std::cout << "model " << m.name << ": " << n << " states, " << pm.set.H.rows()
              << " measurement rows every " << Fmt(pm.period) << " s\n";
    if (!d.unsteady_states.empty())
      std::cout << "no steady state for " << d.unsteady_states.size() << " of " << n
                << " states (unobservable and not stable):\n";
    for (const std::string& name : unsteady_names) std::cout << "  " << name << "\n";
    if (!d.steady_states.empty()) {
      std::cout << "steady filter covariance" << (d.unsteady_states.empty() ? "" : " of the rest")
                << " (" << d.steady_states.size() << " states, discrete Riccati at the period, "
                << method << ", relative residual " << Fmt(d.riccati.relative_residual, 3)
                << "):\n";
      size_t width = 5;
      for (int i : d.steady_states) width = std::max(width, names[static_cast<size_t>(i)].size());
      char line[512];
      std::snprintf(line, sizeof line, "  %-*s  %15s  %15s  %s\n", static_cast<int>(width),
                    "state", "sigma predicted", "sigma updated", "units");
      std::cout << line;
      for (size_t k = 0; k < d.steady_states.size(); ++k) {
        const size_t i = static_cast<size_t>(d.steady_states[k]);
        const Eigen::Index kk = static_cast<Eigen::Index>(k);
        std::snprintf(line, sizeof line, "  %-*s  %15.6g  %15.6g  %s\n", static_cast<int>(width),
                      names[i].c_str(), d.sigma_prior(kk), d.sigma_posterior(kk),
                      m.state_units[i].c_str());
        std::cout << line;
      }
    }
    std::cout << std::flush;
  }
  if (!d.unsteady_states.empty()) {
    PrintError(s.message);
    return kExitNoUniqueSolution;
  }
  return kExitSolved;
}

int RunSteady(const SteadyArgs& args) {
  if (args.top < 0) FailBadInput("--top: must be >= 0");
  if (!args.out.empty()) CheckOutputPath(args.out, "-o");
  const LoadedModel m = LoadModelFile(args.path);
  if (!m.measurements.empty() && !args.no_updates) return RunFilterSteady(args, m);
  const LinearModel& L = m.model;
  const Eigen::Index n = L.num_states();
  ModelSteadyStateOptions options;
  options.top_correlations = args.top;
  const ModelSteadyStateSummary s =
      CallRejectingBadInput([&] { return ModelSteadyState(m, options); });
  if (s.status != Status::kSuccess && s.status != Status::kNoUniqueSolution) {
    PrintError("steady-state analysis failed: " + s.message);
    return kExitFailure;
  }
  const EquationKind kind = s.kind;
  const std::vector<int>& steady = s.steady_states;
  const std::vector<int>& unsteady = s.unsteady_states;
  const Matrix& P = s.P;
  const std::string method = s.method == ModelSteadyStateMethod::kDense
                                 ? std::string(ToString(s.dense_method))
                                 : std::string(ToString(s.method));
  const double residual = s.relative_residual;
  const auto& names = L.states.names();
  auto unit_of = [&m](int i) { return m.state_units[static_cast<size_t>(i)]; };
  const std::vector<StateCorrelation>& corr = s.correlations;
  std::vector<std::string> unsteady_names;
  for (int i : unsteady) unsteady_names.push_back(names[static_cast<size_t>(i)]);

  if (!args.out.empty() && !steady.empty()) WriteMatrixOrStdout(args.out, P);
  PrintWarnings(s.warnings);

  if (args.json) {
    std::string states = "[";
    for (size_t k = 0; k < steady.size(); ++k) {
      const int i = steady[k];
      const Eigen::Index kk = static_cast<Eigen::Index>(k);
      states += std::string(k ? ", " : "") + "{\"name\": \"" +
                JsonEscape(names[static_cast<size_t>(i)]) +
                "\", \"sigma\": " + JsonObject::Number(s.sigma(kk)) +
                ", \"variance\": " + JsonObject::Number(P(kk, kk)) + ", \"units\": \"" +
                JsonEscape(unit_of(i)) + "\"}";
    }
    states += "]";
    std::string cs = "[";
    for (size_t k = 0; k < corr.size(); ++k)
      cs += std::string(k ? ", " : "") + "{\"a\": \"" +
            JsonEscape(names[static_cast<size_t>(steady[static_cast<size_t>(corr[k].a)])]) +
            "\", \"b\": \"" +
            JsonEscape(names[static_cast<size_t>(steady[static_cast<size_t>(corr[k].b)])]) +
            "\", \"rho\": " + JsonObject::Number(corr[k].rho) + "}";
    cs += "]";
    JsonObject json;
    json.Add("command", "steady")
        .Add("model", m.name)
        .Add("n", static_cast<long long>(n))
        .Add("kind", ToString(kind))
        .Add("method", method)
        .Add("complete", unsteady.empty())
        .Add("relative_residual", residual)
        .Add("seconds", s.seconds)
        .Add("iterations", 0)
        .Add("num_steady", static_cast<long long>(steady.size()))
        .AddRaw("states", states)
        .Add("unsteady_states", unsteady_names)
        .AddRaw("correlations", cs)
        .Add("output", args.out)
        .Add("warnings", s.warnings);
    std::cout << json.Str();
  } else {
    std::cout << "model " << m.name << ": " << n << " states, " << ToString(kind) << " time\n";
    if (n == 0) std::cout << "no states: nothing to solve\n";
    if (!unsteady.empty())
      std::cout << "no steady state for " << unsteady.size() << " of " << n
                << " states (their modes are not stable, or they are driven by such modes):\n";
    for (const std::string& name : unsteady_names) std::cout << "  " << name << "\n";
    if (!steady.empty()) {
      std::cout << (unsteady.empty() ? "steady state" : "steady state of the stable part")
                << " (" << steady.size() << " states, " << method
                << ", relative residual " << Fmt(residual, 3) << "):\n";
      size_t width = 5;
      for (int i : steady) width = std::max(width, names[static_cast<size_t>(i)].size());
      std::printf("  %-*s  %15s  %s\n", static_cast<int>(width), "state", "sigma", "units");
      std::fflush(stdout);
      for (size_t k = 0; k < steady.size(); ++k) {
        const int i = steady[k];
        const Eigen::Index kk = static_cast<Eigen::Index>(k);
        char line[512];
        std::snprintf(line, sizeof line, "  %-*s  %15.6g  %s\n", static_cast<int>(width),
                      names[static_cast<size_t>(i)].c_str(), s.sigma(kk),
                      unit_of(i).c_str());
        std::cout << line;
      }
      if (!corr.empty()) {
        std::cout << "strongest correlations:\n";
        for (const StateCorrelation& c : corr)
          std::cout << "  " << names[static_cast<size_t>(steady[static_cast<size_t>(c.a)])]
                    << " ~ " << names[static_cast<size_t>(steady[static_cast<size_t>(c.b)])]
                    << ": " << Fmt(c.rho, 4) << "\n";
      }
    }
    std::cout << std::flush;
  }
  if (!unsteady.empty()) {
    PrintError(s.message);
    return kExitNoUniqueSolution;
  }
  return kExitSolved;
}

}  // namespace

CommandAction SetupSteady(CLI::App* command) {
  auto args = std::make_shared<SteadyArgs>();
  command->add_option("MODEL.yaml", args->path, "the YAML model file")
      ->required()
      ->check(NonEmptyFileName);
  command->add_option("-o", args->out,
                      "write the steady-state covariance (of the states that have one, in "
                      "state order) to this Matrix Market file")
      ->check(NonEmptyFileName);
  command->add_option("--top", args->top, "how many of the strongest correlations to print [5]");
  command->add_flag("--json", args->json, "print one JSON object instead of the text");
  command->add_flag("--no-updates", args->no_updates,
                    "ignore the model's measurements (the unaided steady state)");
  command->footer("Exit status: 0 every state has a steady state, 3 some states have none "
                  "(named on stderr; the stable part is still printed), 2 bad input, 1 failure.");
  return [args]() { return RunSteady(*args); };
}

}  // namespace covprop::cli
