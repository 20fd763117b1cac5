#pragma once
/// \file
/// Pieces of `covprop lyap` shared by its files: the arguments, the text and JSON of its
/// summaries (lyap_output.cpp) and the sparse low-rank path (lyap_low_rank.cpp).

#include <string>
#include <vector>

#include "covprop/solvers/low_rank.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop::cli {

struct LyapArgs {
  std::string kind;
  std::string a_path;
  std::string q_path;
  std::string output;
  std::string e_path;
  std::string b_path;
  std::string factor_path;
  std::string method = "auto";
  bool json = false;
  bool report = false;
};

/// `auto` with --b uses the sparse low-rank solver above this many states.
inline constexpr long long kAutoLowRankMinN = 500;

/// lr-adi or lr-adi-projection (the sparse low-rank methods).
bool IsLowRankMethod(const std::string& name);
/// The dense methods and the low-rank ones, for --method.
std::vector<std::string> AllMethodNames();
/// Rows of a Matrix Market file from its size line, or -1 when the header cannot be read.
long long PeekRows(const std::string& path);
/// The low-rank path: --b B.mtx (Q = B B') to --factor Z.mtx; returns the exit status.
int RunLowRank(const LyapArgs& args, EquationKind kind);

/// "no unique solution: eigenvalues 1 and -1 give l_i + l_j = 0" (at most four pairs).
std::string NoUniqueSolutionText(const LyapunovSummary& s);
/// The JSON summary of a dense solve (n states; factor: --b/--factor).
std::string SummaryJson(const LyapunovSummary& s, const LyapArgs& args, int n, bool factor);
/// The JSON summary of a low-rank solve.
std::string LowRankJson(const LowRankSummary& s, const LyapArgs& args, const char* strategy);

}  // namespace covprop::cli
