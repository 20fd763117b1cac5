/// \file
/// `covprop lyap`: dense continuous Lyapunov (F P + P Fᵀ + Q = 0) and discrete Stein
/// (P = A P Aᵀ + Q) equations, optionally generalized with E, for P or for a factor Z with
/// P = Z Zᵀ when Q = B Bᵀ is given as B. The sparse low-rank path is lyap_low_rank.cpp, the
/// text and JSON of the summaries lyap_output.cpp.

#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "common.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "lyap.hpp"

namespace covprop::cli {
namespace {

int RunLyap(const LyapArgs& args) {
  // Option values first: nothing is read before the command line is known to be consistent.
  EquationKind kind;
  if (!FromString(args.kind, &kind))
    FailBadInput("unknown equation kind '" + args.kind + "' (expected continuous or discrete)");
  if (IsLowRankMethod(args.method)) {
    if (!args.q_path.empty())
      FailBadInput("--method " + args.method + " takes --b B.mtx (Q = B B'), not Q.mtx (" +
                   args.q_path + ")");
    if (!args.output.empty())
      FailBadInput("-o is not used with --b: the factor is written to --factor Z.mtx");
    if (!args.b_path.empty() && args.factor_path.empty())
      FailBadInput("--b needs --factor Z.mtx: the result is the factor Z with P = Z Z'");
    return RunLowRank(args, kind);
  }
  LyapunovOptions options;
  if (!FromString(args.method, &options.method))
    FailBadInput("--method: unknown method '" + args.method + "' (expected one of: " +
                 JoinNames(AllMethodNames()) + ")");

  const bool factor = !args.b_path.empty();
  if (factor && !args.q_path.empty())
    FailBadInput("give either Q.mtx or --b B.mtx, not both (" + args.q_path + " and " +
                 args.b_path + ")");
  if (!factor && args.q_path.empty())
    FailBadInput("missing the right-hand side: give Q.mtx or --b B.mtx");
  if (factor && args.factor_path.empty())
    FailBadInput("--b needs --factor Z.mtx: the result is the factor Z with P = Z Z'");
  if (factor && !args.output.empty())
    FailBadInput("-o is not used with --b: the factor is written to --factor Z.mtx");
  if (!factor && !args.factor_path.empty())
    FailBadInput("--factor is only used with --b B.mtx (for Q.mtx use -o P.mtx)");
  if (!args.output.empty()) CheckOutputPath(args.output, "-o");
  if (factor) CheckOutputPath(args.factor_path, "--factor");
  // auto with --b: the sparse low-rank solver for large problems (dense methods cost O(n^3)
  // time and O(n^2) memory there); small ones keep the exact dense Hammarling factor.
  if (factor && options.method == LyapunovMethod::kAuto &&
      PeekRows(args.a_path) > kAutoLowRankMinN)
    return RunLowRank(args, kind);

  const Matrix A = ReadMatrixChecked(args.a_path);
  if (A.rows() != A.cols())
    FailBadInput(args.a_path + ": A must be square, but it is " + SizeText(A));
  if (A.rows() == 0) FailBadInput(args.a_path + ": A is empty (0 x 0)");
  const std::string a_size = "A (" + args.a_path + ") is " + SizeText(A);

  Matrix rhs;  // Q, or B with Q = B B'
  if (factor) {
    rhs = ReadMatrixChecked(args.b_path);
    if (rhs.rows() != A.rows())
      FailBadInput(args.b_path + ": B is " + SizeText(rhs) + " but " + a_size +
                   "; B needs " + std::to_string(A.rows()) + " rows");
  } else {
    rhs = ReadMatrixChecked(args.q_path);
    if (rhs.rows() != A.rows() || rhs.cols() != A.cols())
      FailBadInput(args.q_path + ": Q is " + SizeText(rhs) + " but " + a_size);
  }
  Matrix E;
  const bool generalized = !args.e_path.empty();
  if (generalized) {
    E = ReadMatrixChecked(args.e_path);
    if (E.rows() != A.rows() || E.cols() != A.cols())
      FailBadInput(args.e_path + ": E is " + SizeText(E) + " but " + a_size);
  }

  LyapunovSolver solver(kind, options);
  Matrix result;
  const Status status = CallRejectingBadInput([&] {
    if (generalized) {
      solver.compute(A, E);
    } else {
      solver.compute(A);
    }
    const Status analyzed = solver.info();
    if (analyzed != Status::kSuccess) return analyzed;
    return factor ? solver.solveFactor(rhs, &result) : solver.solve(rhs, &result);
  });
  LyapunovSummary summary = solver.summary();
  summary.status = status;
  const int n = static_cast<int>(A.rows());

  // Defensive: a "successful" non-finite result is never written.
  if (status == Status::kSuccess && !result.allFinite()) {
    summary.status = Status::kNumericalFailure;
    summary.message = "the computed result has non-finite entries";
  }
  // Without a solution there is no covariance (a summary from a failed compute() may still
  // carry the default true).
  if (summary.status != Status::kSuccess) summary.is_covariance = false;

  if (args.report) {
    std::string report = summary.FullReport();
    if (!report.empty() && report.back() != '\n') report += '\n';
    std::cerr << report << std::flush;
  }
  for (const std::string& w : summary.warnings) PrintWarning(w);

  if (summary.status == Status::kSuccess) {
    WriteMatrixOrStdout(factor ? args.factor_path : args.output, result);
    if (args.json) std::cout << SummaryJson(summary, args, n, factor) << std::flush;
    return kExitSolved;
  }

  if (args.json) std::cout << SummaryJson(summary, args, n, factor) << std::flush;
  if (summary.status == Status::kNoUniqueSolution) {
    PrintError(NoUniqueSolutionText(summary));
    return kExitNoUniqueSolution;
  }
  PrintError(std::string(ToString(summary.status)) + " (method " + ToString(summary.method) +
             ")" + (summary.message.empty() ? std::string() : ": " + summary.message));
  return kExitFailure;
}

}  // namespace

CommandAction SetupLyap(CLI::App* cmd) {
  auto args = std::make_shared<LyapArgs>();
  cmd->add_option("KIND", args->kind,
                  "continuous (F P + P F' + Q = 0) or discrete (P = A P A' + Q)")
      ->required();
  cmd->add_option("A.mtx", args->a_path, "the n x n matrix F (continuous) or A (discrete)")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("Q.mtx", args->q_path,
                  "the n x n right-hand side Q (omit it when --b is given)")
      ->check(NonEmptyFileName);
  cmd->add_option("-o,--output", args->output,
                  "write P to this Matrix Market file (default: standard output)")
      ->check(NonEmptyFileName);
  cmd->add_option("--e", args->e_path,
                  "E of the generalized form A P E' + E P A' + Q = 0 or A P A' - E P E' + Q = 0")
      ->check(NonEmptyFileName);
  cmd->add_option("--b", args->b_path, "n x m factor B with Q = B B' (needs --factor)")
      ->check(NonEmptyFileName);
  cmd->add_option("--factor", args->factor_path,
                  "with --b: write the factor Z with P = Z Z' to this file")
      ->check(NonEmptyFileName);
  cmd->add_option("--method", args->method,
                  "method: " + JoinNames(AllMethodNames()) +
                      " (default auto; lr-adi: sparse low-rank ADI for --b, which auto uses "
                      "for n > 500)");
  cmd->add_flag("--json", args->json,
                "print a JSON summary on standard output (after the matrix if it goes there)");
  cmd->add_flag("--report", args->report, "print the solver's full report on standard error");
  cmd->footer(
      "Exit status: 0 solved (warnings on stderr), 1 solver failure, 2 bad input,\n"
      "3 no unique solution (l_i + l_j = 0 or l_i l_j = 1; the eigenvalues are printed).");
  return [args]() { return RunLyap(*args); };
}

}  // namespace covprop::cli
