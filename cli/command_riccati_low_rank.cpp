/// \file
/// `covprop riccati continuous A.mtx C.mtx R.mtx --b B.mtx --factor Z.mtx [--e E.mtx]`: the
/// low-rank form (Q = B Bᵀ, P ≈ Z Zᵀ, S = 0) of the steady-state filter covariance, by RADI
/// (covprop/solvers/low_rank_riccati.hpp, docs/riccati.md).

#include "command_riccati_low_rank.hpp"

#include <complex>
#include <iostream>
#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "common.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/matrix_market.hpp"
#include "covprop/solvers/low_rank_riccati.hpp"
#include "json.hpp"

namespace covprop::cli {
namespace {

std::string Json(const LowRankRiccatiSummary& s, const RiccatiLowRankArgs& args) {
  JsonObject json;
  json.Add("command", "riccati")
      .Add("n", s.n)
      .Add("p", s.p)
      .Add("m", s.m)
      .Add("kind", "continuous")
      .Add("method", "radi")
      .Add("requested_method", args.method)
      .Add("shift_strategy", "penzl")
      .Add("cross_covariance", false);
  AddLowRankSolve(&json, s, ToString(s.status));
  json.Add("output", args.factor_path);
  if (args.gain_path.empty()) json.AddNull("gain");
  else json.Add("gain", args.gain_path);
  return json.Str();
}

SparseMatrix ReadSparse(const std::string& path) {
  try {
    return ReadMatrixMarketSparse(path);
  } catch (const InputError& e) {
    FailBadInput(e.what());
  }
}

std::string Size(Eigen::Index r, Eigen::Index c) {
  return std::to_string(r) + " x " + std::to_string(c);
}

}  // namespace

bool IsRiccatiLowRankMethod(const std::string& name) { return name == "auto" || name == "radi"; }

int RunRiccatiLowRank(const RiccatiLowRankArgs& args) {
  EquationKind kind;
  if (!FromString(args.kind, &kind))
    FailBadInput("unknown equation kind '" + args.kind + "' (expected continuous or discrete)");
  if (kind != EquationKind::kContinuous) FailBadInput("low-rank form: continuous only");
  if (!IsRiccatiLowRankMethod(args.method))
    FailBadInput("--method: unknown method '" + args.method +
                 "' for the low-rank form --b (expected one of: auto, radi)");
  if (args.factor_path.empty()) FailBadInput("--b B.mtx needs --factor Z.mtx (P = Z Z')");
  CheckOutputPath(args.factor_path, "--factor");
  if (!args.gain_path.empty()) CheckOutputPath(args.gain_path, "--gain");

  const SparseMatrix A = ReadSparse(args.a_path);
  if (A.rows() != A.cols())
    FailBadInput(args.a_path + ": A must be square, but it is " + Size(A.rows(), A.cols()));
  if (A.rows() == 0) FailBadInput(args.a_path + ": A is empty (0 x 0)");
  const std::string a_size = "A (" + args.a_path + ") is " + Size(A.rows(), A.cols());
  const Matrix C = ReadMatrixChecked(args.c_path);
  if (C.cols() != A.rows())
    FailBadInput(args.c_path + ": C is " + SizeText(C) + " but " + a_size + "; C needs " +
                 std::to_string(A.rows()) + " columns");
  const Matrix R = ReadMatrixChecked(args.r_path);
  if (R.rows() != C.rows() || R.cols() != C.rows())
    FailBadInput(args.r_path + ": R is " + SizeText(R) + " but C (" + args.c_path + ") has " +
                 std::to_string(C.rows()) + " rows");
  const Matrix B = ReadMatrixChecked(args.b_path);
  if (B.rows() != A.rows())
    FailBadInput(args.b_path + ": B is " + SizeText(B) + " but " + a_size + "; B needs " +
                 std::to_string(A.rows()) + " rows");
  if (B.cols() == 0) FailBadInput(args.b_path + ": B has no columns");
  SparseMatrix E;
  const bool generalized = !args.e_path.empty();
  if (generalized) {
    E = ReadSparse(args.e_path);
    if (E.rows() != A.rows() || E.cols() != A.cols())
      FailBadInput(args.e_path + ": E is " + Size(E.rows(), E.cols()) + " but " + a_size);
  }

  Matrix Z;
  LowRankRiccatiSummary summary;
  try {
    summary = SolveLowRankRiccati(kind, A, B, C, R, &Z, {}, generalized ? &E : nullptr);
  } catch (const InputError& e) {
    const std::string what = e.what();
    FailBadInput(what.rfind("R ", 0) == 0 ? args.r_path + ": " + what : what);
  }
  if (args.report) std::cerr << summary.FullReport() << std::flush;
  if (summary.status == Status::kSuccess) {
    for (const std::string& w : summary.warnings) PrintWarning(w);
    WriteMatrixOrStdout(args.factor_path, Z);
    if (!args.gain_path.empty()) {
      // K = P C^T R^-1 = Z (C Z)^T R^-1 (S = 0), without forming P.
      const Matrix K = R.llt().solve(C * Z * Z.transpose()).transpose();
      WriteMatrixOrStdout(args.gain_path, K);
    }
    if (args.json) std::cout << Json(summary, args) << std::flush;
    return kExitSolved;
  }
  if (args.json) std::cout << Json(summary, args) << std::flush;
  PrintError(std::string(ToString(summary.status)) + " (method radi): " + summary.message);
  return kExitFailure;
}

}  // namespace covprop::cli
