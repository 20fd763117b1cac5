/// \file
/// `covprop riccati`: the steady-state Kalman filter covariance, continuous
/// (F P + P Fᵀ − (P Cᵀ + S) R⁻¹ (P Cᵀ + S)ᵀ + Q = 0) or discrete (predicted P), optionally
/// with S and E; the gain and the filtered covariance on request. docs/riccati.md.

#include <complex>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "command_riccati_low_rank.hpp"
#include "commands.hpp"
#include "common.hpp"
#include "covprop/core/error.hpp"
#include "covprop/solvers/riccati.hpp"

namespace covprop::cli {
namespace {

struct RiccatiArgs {
  std::string kind, a_path, c_path, q_path, r_path, s_path, e_path;
  std::string output, gain_path, posterior_path;
  std::string b_path, factor_path;  // the low-rank form (command_riccati_low_rank.cpp)
  std::string method = "auto";
  bool json = false;
  bool report = false;
};

std::string Join(const std::vector<std::string>& names) {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + names[i];
  return out;
}

std::string ComplexJson(std::complex<double> z) {
  return "[" + JsonObject::Number(z.real()) + ", " + JsonObject::Number(z.imag()) + "]";
}

std::string SummaryJson(const RiccatiSummary& s, const RiccatiArgs& args) {
  std::string eig = "[", modes = "[";
  for (Eigen::Index i = 0; i < s.closed_loop_eigenvalues.size(); ++i)
    eig += (i ? ", " : "") + ComplexJson(s.closed_loop_eigenvalues(i));
  for (size_t k = 0; k < s.modes.size(); ++k)
    modes += std::string(k ? ", " : "") + "{\"eigenvalue\": " + ComplexJson(s.modes[k].eigenvalue) +
             ", \"undetectable\": " + (s.modes[k].undetectable ? "true" : "false") +
             ", \"undriven\": " + (s.modes[k].undriven ? "true" : "false") + "}";
  JsonObject json;
  json.Add("command", "riccati")
      .Add("n", s.n)
      .Add("p", s.p)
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
      .Add("generalized", s.generalized)
      .Add("cross_covariance", s.cross_covariance)
      .Add("rcond_estimate", s.rcond_estimate)
      .Add("forward_error_bound", s.forward_error_bound)
      .Add("spectral_abscissa", s.spectral_abscissa)
      .Add("spectral_radius", s.spectral_radius)
      .AddRaw("closed_loop_eigenvalues", eig + "]")
      .AddRaw("modes", modes + "]");
  auto path = [&](const char* key, const std::string& p) {
    if (p.empty()) json.AddNull(key);
    else json.Add(key, p);
  };
  path("output", args.output);
  path("gain", args.gain_path);
  path("posterior", args.posterior_path);
  return json.Str();
}

// The library names the matrix first ("R must be ..."): name its file too.
[[noreturn]] void FailNamingFile(const RiccatiArgs& args, const std::string& what) {
  const std::pair<char, const std::string*> files[] = {
      {'A', &args.a_path}, {'C', &args.c_path}, {'Q', &args.q_path},
      {'R', &args.r_path}, {'S', &args.s_path}, {'E', &args.e_path}};
  for (const auto& [name, file] : files)
    if (what.size() > 1 && what[0] == name && what[1] == ' ' && !file->empty())
      FailBadInput(*file + ": " + what);
  FailBadInput(what);
}

// With --b the Q positional is absent: the third positional is R.
int RunRiccatiLowRankForm(const RiccatiArgs& args) {
  if (!args.r_path.empty())
    FailBadInput("with --b B.mtx (Q = B B') give A.mtx C.mtx R.mtx, not Q.mtx: '" +
                 args.r_path + "' is one positional too many");
  if (!args.s_path.empty()) FailBadInput("--s: the low-rank form --b has S = 0");
  if (!args.output.empty()) FailBadInput("-o: the low-rank form --b writes Z (--factor), not P");
  if (!args.posterior_path.empty())
    FailBadInput("--posterior is only defined for discrete equations (the filtered covariance)");
  RiccatiLowRankArgs lr;
  lr.kind = args.kind;
  lr.a_path = args.a_path;
  lr.c_path = args.c_path;
  lr.r_path = args.q_path;
  lr.b_path = args.b_path;
  lr.e_path = args.e_path;
  lr.factor_path = args.factor_path;
  lr.gain_path = args.gain_path;
  lr.method = args.method;
  lr.json = args.json;
  lr.report = args.report;
  return RunRiccatiLowRank(lr);
}

int RunRiccati(const RiccatiArgs& args) {
  if (!args.b_path.empty()) return RunRiccatiLowRankForm(args);
  if (!args.factor_path.empty()) FailBadInput("--factor needs --b B.mtx (the low-rank form)");
  if (args.r_path.empty())
    FailBadInput("missing R.mtx: give A.mtx C.mtx Q.mtx R.mtx (or A.mtx C.mtx R.mtx --b B.mtx)");
  EquationKind kind;
  if (!FromString(args.kind, &kind))
    FailBadInput("unknown equation kind '" + args.kind + "' (expected continuous or discrete)");
  RiccatiOptions options;
  if (!FromString(args.method, &options.method))
    FailBadInput("--method: unknown method '" + args.method + "' (expected one of: " +
                 Join(RiccatiMethodNames()) + ")");
  if (kind == EquationKind::kContinuous && !args.posterior_path.empty())
    FailBadInput("--posterior is only defined for discrete equations (the filtered covariance)");
  if (!args.output.empty()) CheckOutputPath(args.output, "-o");
  if (!args.gain_path.empty()) CheckOutputPath(args.gain_path, "--gain");
  if (!args.posterior_path.empty()) CheckOutputPath(args.posterior_path, "--posterior");

  const Matrix A = ReadMatrixChecked(args.a_path);
  if (A.rows() != A.cols())
    FailBadInput(args.a_path + ": A must be square, but it is " + SizeText(A));
  if (A.rows() == 0) FailBadInput(args.a_path + ": A is empty (0 x 0)");
  const std::string a_size = "A (" + args.a_path + ") is " + SizeText(A);
  const Matrix C = ReadMatrixChecked(args.c_path);
  if (C.cols() != A.rows())
    FailBadInput(args.c_path + ": C is " + SizeText(C) + " but " + a_size + "; C needs " +
                 std::to_string(A.rows()) + " columns");
  const Matrix Q = ReadMatrixChecked(args.q_path);
  if (Q.rows() != A.rows() || Q.cols() != A.cols())
    FailBadInput(args.q_path + ": Q is " + SizeText(Q) + " but " + a_size);
  const Matrix R = ReadMatrixChecked(args.r_path);
  if (R.rows() != C.rows() || R.cols() != C.rows())
    FailBadInput(args.r_path + ": R is " + SizeText(R) + " but C (" + args.c_path + ") has " +
                 std::to_string(C.rows()) + " rows");
  Matrix S, E;
  if (!args.s_path.empty()) {
    S = ReadMatrixChecked(args.s_path);
    if (S.rows() != A.rows() || S.cols() != C.rows())
      FailBadInput(args.s_path + ": S is " + SizeText(S) + " but must be " +
                   std::to_string(A.rows()) + " x " + std::to_string(C.rows()));
  }
  if (!args.e_path.empty()) {
    E = ReadMatrixChecked(args.e_path);
    if (E.rows() != A.rows() || E.cols() != A.cols())
      FailBadInput(args.e_path + ": E is " + SizeText(E) + " but " + a_size);
  }
  const Matrix* Sp = args.s_path.empty() ? nullptr : &S;
  const Matrix* Ep = args.e_path.empty() ? nullptr : &E;

  Matrix P;
  RiccatiSummary summary;
  try {
    summary = SolveRiccati(kind, A, C, Q, R, &P, options, Sp, Ep);
  } catch (const InputError& e) {
    FailNamingFile(args, e.what());
  }
  if (args.report) std::cerr << summary.FullReport() << std::flush;
  if (summary.status == Status::kSuccess) {
    // (A failed solve prints its one diagnostic line only; its warnings are in the JSON.)
    for (const std::string& w : summary.warnings) PrintWarning(w);
    Matrix K, Pf;
    if (!args.gain_path.empty()) K = RiccatiGain(kind, A, C, R, P, Sp, Ep);
    if (!args.posterior_path.empty()) Pf = FilteredCovariance(C, R, P);
    WriteMatrixOrStdout(args.output, P);
    if (!args.gain_path.empty()) WriteMatrixOrStdout(args.gain_path, K);
    if (!args.posterior_path.empty()) WriteMatrixOrStdout(args.posterior_path, Pf);
    if (args.json) std::cout << SummaryJson(summary, args) << std::flush;
    return kExitSolved;
  }
  if (args.json) std::cout << SummaryJson(summary, args) << std::flush;
  if (summary.status == Status::kNoUniqueSolution) {
    const std::string prefix = "no stabilizing solution";
    PrintError(summary.message.rfind(prefix, 0) == 0 ? summary.message
                                                      : prefix + ": " + summary.message);
    return kExitNoUniqueSolution;
  }
  if (summary.status == Status::kNotPositiveDefinite) {
    PrintError(args.r_path + ": " + summary.message);
    return kExitBadInput;
  }
  PrintError(std::string(ToString(summary.status)) + " (method " + ToString(summary.method) +
             ")" + (summary.message.empty() ? std::string() : ": " + summary.message));
  return kExitFailure;
}

}  // namespace

CommandAction SetupRiccati(CLI::App* cmd) {
  auto args = std::make_shared<RiccatiArgs>();
  cmd->add_option("KIND", args->kind, "continuous or discrete (predicted covariance)")
      ->required();
  cmd->add_option("A.mtx", args->a_path, "the n x n matrix F (continuous) or A (discrete)")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("C.mtx", args->c_path, "the p x n measurement matrix C")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("Q.mtx", args->q_path,
                  "the n x n process noise covariance Q (symmetric); absent with --b")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("R.mtx", args->r_path,
                  "the p x p measurement noise covariance R (positive definite; discrete: "
                  "semidefinite allowed)")
      ->check(NonEmptyFileName);
  cmd->add_option("--b", args->b_path,
                  "low-rank form (continuous, S = 0, sparse A and E): Q = B B' with the n x m "
                  "B; then the positionals are A.mtx C.mtx R.mtx and Z goes to --factor")
      ->check(NonEmptyFileName);
  cmd->add_option("--factor", args->factor_path,
                  "with --b: write the n x r factor Z, P ~ Z Z', to this file")
      ->check(NonEmptyFileName);
  cmd->add_option("--s", args->s_path, "n x p cross-covariance S = E[w v']")
      ->check(NonEmptyFileName);
  cmd->add_option("--e", args->e_path, "n x n nonsingular E of the descriptor form")
      ->check(NonEmptyFileName);
  cmd->add_option("-o,--output", args->output,
                  "write P to this Matrix Market file (default: standard output)")
      ->check(NonEmptyFileName);
  cmd->add_option("--gain", args->gain_path, "write the n x p filter gain K to this file")
      ->check(NonEmptyFileName);
  cmd->add_option("--posterior", args->posterior_path,
                  "discrete: write the filtered covariance P - P C' (C P C' + R)^-1 C P")
      ->check(NonEmptyFileName);
  cmd->add_option("--method", args->method,
                  "method: " + Join(RiccatiMethodNames()) + " (default auto); with --b: radi");
  cmd->add_flag("--json", args->json,
                "print a JSON summary on standard output (after the matrix if it goes there)");
  cmd->add_flag("--report", args->report, "print the solver's full report on standard error");
  cmd->footer(
      "Exit status: 0 solved (warnings on stderr), 1 solver failure, 2 bad input (including R\n"
      "or C P C' + R not positive definite), 3 no stabilizing solution (the modes are printed).");
  return [args]() { return RunRiccati(*args); };
}

}  // namespace covprop::cli
