/// \file
/// `covprop propagate`: N steps of P <- Phi P Phi' + Qd from P0 (docs/discretization.md).
/// The block structure of Phi is detected from its sparsity pattern (DetectPartition) and the
/// block-sparse kernel runs when it saves work (docs/propagation.md); the output is the dense P
/// either way, as docs/conventions.md fixes it.

#include <charconv>
#include <limits>
#include <iostream>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "common.hpp"
#include "covprop/solvers/propagation.hpp"

namespace covprop::cli {
namespace {

struct PropagateArgs {
  std::string phi_path;
  std::string qd_path;
  std::string p0_path;
  std::string steps_text;
  std::string output;
  bool json = false;
};

// A whole number >= 0 written in digits only ("-1", "+3", "1.5", "1e3", " 7" are not).
long long ParseSteps(const std::string& text) {
  const std::string what = "--steps: '" + text + "' is not a whole number >= 0 written in digits";
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
    FailBadInput(what);
  long long v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec == std::errc::result_out_of_range)
    FailBadInput("--steps: '" + text + "' is too large (at most " +
                 std::to_string(std::numeric_limits<long long>::max()) + ")");
  if (ec != std::errc() || end != text.data() + text.size()) FailBadInput(what);
  return v;
}

std::string BlockSizesJson(const std::vector<Eigen::Index>& sizes) {
  std::string out = "[";
  for (size_t i = 0; i < sizes.size(); ++i) {
    if (i) out += ", ";
    out += std::to_string(sizes[i]);
  }
  return out + "]";
}

std::string SummaryJson(const PropagationSummary& s, const PropagateArgs& args, int n,
                        long long requested) {
  JsonObject json;
  json.Add("command", "propagate")
      .Add("n", n)
      .Add("kind", "propagate")
      .Add("method", "recursion")
      .Add("kernel", ToString(s.method))
      .AddRaw("block_sizes", BlockSizesJson(s.block_sizes))
      .Add("status", ToString(s.status))
      .Add("message", s.message)
      .Add("relative_residual", s.relative_asymmetry)
      .Add("seconds", s.seconds)
      .Add("seconds_per_step", s.seconds_per_step)
      .Add("iterations", s.steps)
      .Add("steps", s.steps)
      .Add("requested_steps", requested)
      .Add("symmetric", s.symmetric)
      .Add("warnings", s.warnings);
  if (args.output.empty()) {
    json.AddNull("output");
  } else {
    json.Add("output", args.output);
  }
  return json.Str();
}

int RunPropagate(const PropagateArgs& args) {
  const long long steps = ParseSteps(args.steps_text);
  if (!args.output.empty()) CheckOutputPath(args.output, "-o");

  const Matrix Phi = ReadMatrixChecked(args.phi_path);
  if (Phi.rows() != Phi.cols())
    FailBadInput(args.phi_path + ": Phi must be square, but it is " + SizeText(Phi));
  if (Phi.rows() == 0) FailBadInput(args.phi_path + ": Phi is empty (0 x 0)");
  const std::string phi_size = "Phi (" + args.phi_path + ") is " + SizeText(Phi);
  const Matrix Qd = ReadMatrixChecked(args.qd_path);
  if (Qd.rows() != Phi.rows() || Qd.cols() != Phi.cols())
    FailBadInput(args.qd_path + ": Qd is " + SizeText(Qd) + " but " + phi_size);
  Matrix P = ReadMatrixChecked(args.p0_path);
  if (P.rows() != Phi.rows() || P.cols() != Phi.cols())
    FailBadInput(args.p0_path + ": P0 is " + SizeText(P) + " but " + phi_size);

  const PropagationSummary summary =
      CallRejectingBadInput([&] { return Propagate(Phi, Qd, &P, steps, PropagationOptions{}); });
  const int n = static_cast<int>(Phi.rows());
  for (const std::string& w : summary.warnings) PrintWarning(w);
  if (summary.status == Status::kCancelled) ThrowIfInterrupted();
  if (summary.status != Status::kSuccess) {
    if (args.json) std::cout << SummaryJson(summary, args, n, steps) << std::flush;
    PrintError("propagation failed: " + summary.message);
    return kExitFailure;
  }
  WriteMatrixOrStdout(args.output, P);
  if (args.json) std::cout << SummaryJson(summary, args, n, steps) << std::flush;
  return kExitSolved;
}

}  // namespace

CommandAction SetupPropagate(CLI::App* cmd) {
  auto args = std::make_shared<PropagateArgs>();
  cmd->add_option("PHI.mtx", args->phi_path, "the n x n state transition matrix Phi")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("QD.mtx", args->qd_path, "the n x n process noise covariance Qd")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("P0.mtx", args->p0_path, "the n x n initial covariance P0")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("--steps", args->steps_text, "number of steps N: a whole number >= 0")
      ->required();
  cmd->add_option("-o,--output", args->output,
                  "write the final P to this file (default: standard output)")
      ->check(NonEmptyFileName);
  cmd->add_flag("--json", args->json,
                "print a JSON summary on standard output (after the matrix if it goes there)");
  cmd->footer("Exit status: 0 done (warnings on stderr), 1 failure (P overflowed), 2 bad input.");
  return [args]() { return RunPropagate(*args); };
}

}  // namespace covprop::cli
