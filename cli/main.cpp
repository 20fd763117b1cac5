/// \file
/// Entry point of the `covprop` command-line tool: builds the command table, parses the command
/// line with CLI11 and maps every failure to one line on stderr and an exit status of
/// docs/conventions.md (0 solved, 1 anything else, 2 bad input, 3 no unique solution), plus 130
/// for a
/// run stopped by SIGINT (docs/reliability.md).
///
/// Interrupts: the first SIGINT (or SIGTERM) only sets covprop's cancellation flag
/// (core/cancel.hpp); long library loops poll it and stop, and no result file is written
/// (WriteMatrixOrStdout refuses after it). If the run has not stopped kInterruptGraceSeconds
/// later, or on a second SIGINT, the process exits at once with status 130 (the atomic writers
/// never leave a partial result under the output name; at worst a hidden temporary file).

#include <signal.h>
#include <unistd.h>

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
#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"

#ifndef COVPROP_VERSION
#define COVPROP_VERSION "unknown"
#endif

namespace covprop::cli {
namespace {

// How long a run may take to stop after the first interrupt before it is ended at once.
constexpr unsigned kInterruptGraceSeconds = 5;

volatile sig_atomic_t g_interrupts = 0;

// Only async-signal-safe calls here: write(2), alarm(2), _exit(2) and a lock-free atomic store.
void WriteRaw(const char* text) {
  size_t len = 0;
  while (text[len]) ++len;
  ssize_t ignored = ::write(STDERR_FILENO, text, len);
  (void)ignored;
}

void OnInterrupt(int) {
  // A read and a write, not ++ (deprecated on volatile in C++20). SIGINT and SIGTERM are
  // blocked while this runs (InstallInterruptHandlers), so no count is lost between them.
  const sig_atomic_t earlier = g_interrupts;
  g_interrupts = earlier + 1;
  if (earlier == 0) {
    covprop::RequestCancellation();
    ::alarm(kInterruptGraceSeconds);
    return;
  }
  WriteRaw("covprop: interrupted again: quitting at once\n");
  ::_exit(kExitInterrupted);
}

void OnGraceExpired(int) {
  WriteRaw("covprop: interrupted: the run did not stop in time; quitting at once\n");
  ::_exit(kExitInterrupted);
}

void InstallInterruptHandlers() {
  struct sigaction action {};
  sigemptyset(&action.sa_mask);
  sigaddset(&action.sa_mask, SIGINT);
  sigaddset(&action.sa_mask, SIGTERM);
  action.sa_flags = SA_RESTART;  // reads and writes in progress continue; loops poll the flag
  action.sa_handler = &OnInterrupt;
  ::sigaction(SIGINT, &action, nullptr);
  ::sigaction(SIGTERM, &action, nullptr);
  action.sa_handler = &OnGraceExpired;
  ::sigaction(SIGALRM, &action, nullptr);
}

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
    {"riccati", "Steady-state Kalman filter covariance: continuous or discrete algebraic Riccati "
                "equation (stabilizing solution), with the gain and the filtered covariance.",
     &SetupRiccati},
    {"allan", "Allan variance of a model output (theory) or of recorded data, with a model fit.",
     &SetupAllan},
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
      "option), 3 the equation has no unique solution, 130 interrupted (SIGINT; no result\n"
      "written). Run 'covprop COMMAND --help' for a command's options.");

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

  for (auto& [sub, action] : actions) {
    if (!sub->parsed()) continue;
    const int code = action();
    // A loop that stopped early on the interrupt reports its own status; the exit status is
    // the interrupt's whatever that was (a run that had finished before it keeps its own).
    if (code != kExitSolved && CancellationRequested()) {
      PrintError("interrupted: stopped before writing any result");
      return kExitInterrupted;
    }
    return code;
  }
  PrintError("no command given (see 'covprop --help')");
  return kExitBadInput;
}

}  // namespace
}  // namespace covprop::cli

int main(int argc, char** argv) {
  using namespace covprop::cli;
  // A closed pipe must give a write error (exit 1), not a death by signal.
  std::signal(SIGPIPE, SIG_IGN);
  InstallInterruptHandlers();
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
