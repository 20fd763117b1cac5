#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "common.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/matrix_market.hpp"
#include "lyap.hpp"

namespace covprop::cli {
namespace {

// Sparse low-rank methods, by name; `auto` with --b uses the first for n > kAutoLowRankMinN.
const char* const kLowRankMethods[] = {"lr-adi", "lr-adi-projection"};

}  // namespace

bool IsLowRankMethod(const std::string& name) {
  for (const char* m : kLowRankMethods)
    if (name == m) return true;
  return false;
}

std::vector<std::string> AllMethodNames() {
  std::vector<std::string> names = LyapunovMethodNames();
  for (const char* m : kLowRankMethods) names.push_back(m);
  return names;
}

// Rows of a Matrix Market file from its size line, or -1 when the header cannot be read (the
// real reader then reports what is wrong).
long long PeekRows(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line) || line.rfind("%%MatrixMarket", 0) != 0) return -1;
  while (std::getline(in, line)) {
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '%') continue;
    std::istringstream size(line);
    long long rows = -1;
    return (size >> rows) ? rows : -1;
  }
  return -1;
}

namespace {

SparseMatrix ReadSparseChecked(const std::string& path) {
  try {
    return ReadMatrixMarketSparse(path);
  } catch (const InputError& e) {
    FailBadInput(e.what());
  }
}

}  // namespace

int RunLowRank(const LyapArgs& args, EquationKind kind) {
  if (args.b_path.empty())
    FailBadInput("--method " + args.method + " needs --b B.mtx (Q = B B') and --factor Z.mtx");
  CheckOutputPath(args.factor_path, "--factor");
  LowRankOptions options;
  const char* strategy = "penzl";
  if (args.method == "lr-adi-projection") {
    options.shift_strategy = ShiftStrategy::kProjection;
    strategy = "projection";
  }
  const SparseMatrix A = ReadSparseChecked(args.a_path);
  const std::string a_size =
      "A (" + args.a_path + ") is " + std::to_string(A.rows()) + " x " + std::to_string(A.cols());
  if (A.rows() != A.cols()) FailBadInput(args.a_path + ": A must be square, but it is " +
                                         std::to_string(A.rows()) + " x " +
                                         std::to_string(A.cols()));
  if (A.rows() == 0) FailBadInput(args.a_path + ": A is empty (0 x 0)");
  const Matrix B = ReadMatrixChecked(args.b_path);
  if (B.rows() != A.rows())
    FailBadInput(args.b_path + ": B is " + SizeText(B) + " but " + a_size + "; B needs " +
                 std::to_string(A.rows()) + " rows");
  if (B.cols() == 0) FailBadInput(args.b_path + ": B has no columns");
  SparseMatrix E;
  const bool generalized = !args.e_path.empty();
  if (generalized) {
    E = ReadSparseChecked(args.e_path);
    if (E.rows() != A.rows() || E.cols() != A.cols())
      FailBadInput(args.e_path + ": E is " + std::to_string(E.rows()) + " x " +
                   std::to_string(E.cols()) + " but " + a_size);
  }
  Matrix Z;
  LowRankSummary summary = CallRejectingBadInput([&] {
    return SolveLowRankLyapunov(kind, A, B, &Z, options, generalized ? &E : nullptr);
  });
  if (summary.status == Status::kSuccess && !Z.allFinite()) {
    summary.status = Status::kNumericalFailure;
    summary.message = "the computed factor has non-finite entries";
  }
  if (args.report) {
    std::string report = summary.FullReport();
    if (!report.empty() && report.back() != '\n') report += '\n';
    std::cerr << report << std::flush;
  }
  for (const std::string& w : summary.warnings) PrintWarning(w);
  if (summary.status == Status::kSuccess) {
    WriteMatrixOrStdout(args.factor_path, Z);
    if (args.json) std::cout << LowRankJson(summary, args, strategy) << std::flush;
    return kExitSolved;
  }
  if (args.json) std::cout << LowRankJson(summary, args, strategy) << std::flush;
  if (summary.status == Status::kNoUniqueSolution) {
    PrintError("no unique solution: " + summary.message);
    return kExitNoUniqueSolution;
  }
  PrintError(std::string(ToString(summary.status)) + " (method lr-adi): " + summary.message);
  return kExitFailure;
}

}  // namespace covprop::cli
