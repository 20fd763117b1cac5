/// \file
/// Entry point of the `covprop` command-line tool: builds the command table, parses the command
/// line with CLI11 and maps every failure to one line on stderr and an exit status of
/// CONTRACTS.md (0 solved, 1 anything else, 2 bad input, 3 no unique solution).

#include <csignal>
#include <exception>
#include <iostream>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "common.hpp"
#include "covprop/core/error.hpp"

#ifndef COVPROP_VERSION
#define COVPROP_VERSION "unknown"
#endif

namespace covprop::cli {
namespace {

struct CommandEntry {
  const char* name;
  const char* description;
  CommandAction (*setup)(CLI::App*);
};

// One row per command; later commands (discretize, propagate, ...) slot in here.
const CommandEntry kCommands[] = {
    {"lyap", "Solve a continuous (F P + P F' + Q = 0) or discrete (P = A P A' + Q) Lyapunov "
             "equation for the steady-state covariance P.",
     &SetupLyap},
    {"show", "Print a matrix readably; for a covariance also the standard deviations and the "
             "strongest correlations.",
     &SetupShow},
    {"discretize", "Discretize dx/dt = F x + G w: Phi = exp(F dt) and Qd (Van Loan).",
     &SetupDiscretize},
    {"propagate", "Propagate P <- Phi P Phi' + Qd for N steps from P0.", &SetupPropagate},
    {"model", "Inspect a YAML model file or export its matrices (F, G, Qc, Phi, Qd, H, R).",
     &SetupModel},
    {"steady", "Steady-state covariance of a YAML model (sigma per state, correlations).",
     &SetupSteady},
    {"psd", "Power spectral density and autocorrelation of a model output.", &SetupPsd},
    {"analyze", "Covariance analysis over time: sigma growth per state and the error budget.",
     &SetupAnalyze},
    {"simulate", "Monte Carlo simulation of a model against its propagated covariance.",
     &SetupSimulate},
};

// The deepest subcommand that was named on the command line, for the "see --help" hint.
std::string ParsedCommandPath(const CLI::App& app) {
  std::string path = "covprop";
  const CLI::App* current = &app;
  while (current) {
    const CLI::App* next = nullptr;
    for (const CLI::App* sub : current->get_subcommands()) {
      if (sub->parsed()) {
        next = sub;
        break;
      }
    }
    if (next) path += " " + next->get_name();
    current = next;
  }
  return path;
}

int Run(int argc, char** argv) {
  CLI::App app{"covprop: steady-state covariance of linear stochastic systems.", "covprop"};
  app.set_version_flag("--version", std::string("covprop ") + COVPROP_VERSION);
  app.require_subcommand(1);
  app.footer(
      "Exit status: 0 solved, 1 solver failure or internal error, 2 bad input (file, size,\n"
      "option), 3 the equation has no unique solution. Run 'covprop COMMAND --help' for a\n"
      "command's options.");

  std::vector<std::pair<CLI::App*, CommandAction>> actions;
  for (const CommandEntry& entry : kCommands) {
    CLI::App* sub = app.add_subcommand(entry.name, entry.description);
    actions.emplace_back(sub, entry.setup(sub));
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version are "errors" with exit code 0: CLI11 prints them on stdout.
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    PrintError(OneLine(e.what()) + " (see '" + ParsedCommandPath(app) + " --help')");
    return kExitBadInput;
  }

  for (auto& [sub, action] : actions)
    if (sub->parsed()) return action();
  PrintError("no command given (see 'covprop --help')");
  return kExitBadInput;
}

}  // namespace
}  // namespace covprop::cli

int main(int argc, char** argv) {
  using namespace covprop::cli;
  // A closed pipe must give a write error (exit 1), not a death by signal.
  std::signal(SIGPIPE, SIG_IGN);
  try {
    return Run(argc, argv);
  } catch (const CliError& e) {
    PrintError(e.what());
    return e.code();
  } catch (const covprop::InputError& e) {
    PrintError(e.what());
    return kExitBadInput;
  } catch (const std::bad_alloc&) {
    PrintError("out of memory");
    return kExitFailure;
  } catch (const std::exception& e) {
    PrintError(std::string("internal error: ") + e.what());
    return kExitFailure;
  } catch (...) {
    PrintError("internal error: unknown exception");
    return kExitFailure;
  }
}
