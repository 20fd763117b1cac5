#pragma once
/// \file
/// The low-rank form of `covprop riccati` (command_riccati_low_rank.cpp): `--b B.mtx --factor
/// Z.mtx` instead of Q.mtx, solved by RADI (docs/riccati.md, "Low-rank form: RADI").

#include <string>

namespace covprop::cli {

struct RiccatiLowRankArgs {
  std::string kind, a_path, c_path, r_path, b_path, e_path, factor_path, gain_path;
  std::string method = "auto";
  bool json = false;
  bool report = false;
};

/// Method names of the low-rank form (`auto` is `radi`).
bool IsRiccatiLowRankMethod(const std::string& name);
/// Runs the low-rank solve and writes Z (and the gain); returns the exit status.
int RunRiccatiLowRank(const RiccatiLowRankArgs& args);

}  // namespace covprop::cli
