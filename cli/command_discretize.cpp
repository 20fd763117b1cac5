/// \file
/// `covprop discretize`: Phi = exp(F dt) and Qd = int_0^dt exp(F s) G Qc G' exp(F' s) ds of a
/// continuous-time model (Van Loan by default; docs/discretization.md).

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "common.hpp"
#include "covprop/solvers/discretization.hpp"

namespace covprop::cli {
namespace {

struct DiscretizeArgs {
  std::string f_path;
  std::string qc_path;
  std::string dt_text;
  std::string g_path;
  std::string phi_path;
  std::string qd_path;
  std::string method = "auto";
  std::string order_text;
  bool json = false;
};

// A finite decimal number > 0, the whole text ("1e999", "nan", "inf", "0x1p3", " 1" are not).
double ParseStep(const std::string& text) {
  const std::string what = "--dt: '" + text + "' is not a finite number > 0 (seconds)";
  if (text.empty() || text.find_first_not_of("0123456789.eE+-") != std::string::npos)
    FailBadInput(what);
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(v) || !(v > 0)) FailBadInput(what);
  if (errno == ERANGE && v > 1.0) FailBadInput(what);  // overflow (underflow to a tiny v is > 0)
  return v;
}

std::string SummaryJson(const DiscretizationSummary& r, const DiscretizeArgs& args, int n,
                        double dt) {
  JsonObject json;
  json.Add("command", "discretize")
      .Add("n", n)
      .Add("kind", "discretize")
      .Add("method", r.MethodName())
      .Add("requested_method", args.method)
      .Add("status", ToString(r.status))
      .Add("message", r.message)
      .Add("relative_residual", r.symmetry_defect)
      .Add("seconds", r.seconds)
      .Add("iterations", 0)
      .Add("squarings", r.squarings)
      .Add("blocks", r.blocks)
      .Add("exponentials", r.exponentials);
  if (std::isnan(r.phi_error)) {
    json.AddNull("phi_error").AddNull("qd_error");
  } else {
    json.Add("phi_error", r.phi_error).Add("qd_error", r.qd_error);
  }
  json.Add("dt", dt)
      .Add("warnings", r.warnings)
      .Add("phi", args.phi_path)
      .Add("qd", args.qd_path);
  return json.Str();
}

int RunDiscretize(const DiscretizeArgs& args) {
  DiscretizationOptions options;
  if (!FromString(args.method, &options.method))
    FailBadInput("--method: unknown method '" + args.method + "' (expected one of: " +
                 JoinNames(DiscretizationMethodNames()) + ")");
  if (!args.order_text.empty()) {
    if (options.method != DiscretizationOptions::Method::kTaylor)
      FailBadInput("--order applies to --method taylor only");
    const std::string& t = args.order_text;
    if (t.empty() || t.size() > 2 || t.find_first_not_of("0123456789") != std::string::npos ||
        std::stoi(t) < 1 || std::stoi(t) > 30)
      FailBadInput("--order: '" + t + "' is not a whole number from 1 to 30");
    options.taylor_order = std::stoi(t);
  }
  const double dt = ParseStep(args.dt_text);
  CheckOutputPath(args.phi_path, "--phi");
  CheckOutputPath(args.qd_path, "--qd");
  {
    namespace fs = std::filesystem;
    std::error_code ec;
    const bool same =
        fs::weakly_canonical(args.phi_path, ec) == fs::weakly_canonical(args.qd_path, ec);
    if (args.phi_path == args.qd_path || (!ec && same))
      FailBadInput("--phi and --qd name the same file (" + args.phi_path + ")");
  }

  const Matrix F = ReadMatrixChecked(args.f_path);
  if (F.rows() != F.cols())
    FailBadInput(args.f_path + ": F must be square, but it is " + SizeText(F));
  if (F.rows() == 0) FailBadInput(args.f_path + ": F is empty (0 x 0)");
  const std::string f_size = "F (" + args.f_path + ") is " + SizeText(F);
  const Matrix Qc = ReadMatrixChecked(args.qc_path);
  const bool has_g = !args.g_path.empty();
  Matrix G;
  if (has_g) {
    G = ReadMatrixChecked(args.g_path);
    if (G.rows() != F.rows())
      FailBadInput(args.g_path + ": G is " + SizeText(G) + " but " + f_size + "; G needs " +
                   std::to_string(F.rows()) + " rows");
    if (Qc.rows() != G.cols() || Qc.cols() != G.cols())
      FailBadInput(args.qc_path + ": Qc is " + SizeText(Qc) + " but G (" + args.g_path +
                   ") is " + SizeText(G) + "; Qc must be " + std::to_string(G.cols()) + " x " +
                   std::to_string(G.cols()));
  } else if (Qc.rows() != F.rows() || Qc.cols() != F.cols()) {
    FailBadInput(args.qc_path + ": Qc is " + SizeText(Qc) + " but " + f_size +
                 " (without --g, Qc must be n x n)");
  }

  const DiscretizationSummary result = CallRejectingBadInput(
      [&] { return has_g ? Discretize(F, G, Qc, dt, options) : Discretize(F, Qc, dt, options); });
  const int n = static_cast<int>(F.rows());
  for (const std::string& w : result.warnings) PrintWarning(w);
  if (result.status != Status::kSuccess) {
    if (args.json) std::cout << SummaryJson(result, args, n, dt) << std::flush;
    PrintError("discretization failed: " + result.message);
    return kExitFailure;
  }

  WriteMatrixOrStdout(args.phi_path, result.Phi);
  try {
    WriteMatrixOrStdout(args.qd_path, result.Qd);
  } catch (...) {
    // Both files or neither: Phi alone would look like a finished result.
    std::error_code ec;
    std::filesystem::remove(args.phi_path, ec);
    throw;
  }
  if (args.json) std::cout << SummaryJson(result, args, n, dt) << std::flush;
  return kExitSolved;
}

}  // namespace

CommandAction SetupDiscretize(CLI::App* cmd) {
  auto args = std::make_shared<DiscretizeArgs>();
  cmd->add_option("F.mtx", args->f_path, "the n x n dynamics matrix F of dx/dt = F x + G w")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("Qc.mtx", args->qc_path,
                  "white-noise intensity Qc (m x m with --g, else n x n)")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("--dt", args->dt_text, "the sampling step in seconds: a finite number > 0")
      ->required();
  cmd->add_option("--g", args->g_path, "the n x m noise input matrix G (default: identity)")
      ->check(NonEmptyFileName);
  cmd->add_option("--phi", args->phi_path, "write Phi = exp(F dt) to this file")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("--qd", args->qd_path, "write the process noise covariance Qd to this file")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("--method", args->method,
                  "auto (the default: structured for n >= 16, else van-loan), van-loan (exact "
                  "to rounding), structured (Van Loan per independent block and per "
                  "sensor-to-navigation subsystem; same result), taylor (series of order "
                  "--order, eq. 4.132) or taylor1 (first order: Phi = I + F dt, Qd = G Qc G' dt)");
  cmd->add_option("--order", args->order_text, "order of --method taylor (1 to 30, default 4)");
  cmd->add_flag("--json", args->json, "print a JSON summary on standard output");
  cmd->footer("Exit status: 0 done (warnings on stderr), 1 failure (overflow), 2 bad input.");
  return [args]() { return RunDiscretize(*args); };
}

}  // namespace covprop::cli
