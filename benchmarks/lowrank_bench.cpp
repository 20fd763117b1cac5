/// \file
/// Low-rank ADI on the Oberwolfach steel-rail models (Benner & Saak), n = 1357, 5177, 20209,
/// 79841: A X E^T + E X A^T + B B^T = 0 to contract relative residual <= 1e-10.
///
/// The Oberwolfach rail models (not in the repository; docs/references.md#data), looked for in
/// ../shared/data/rail next to the repository or in $COVPROP_RAIL_DIR; each size is
/// skipped when its files are absent. Two cases per size:
///   LowRankRail/n       covprop defaults (10 shifts: Wachspress's over the Ritz range of the
///                       symmetric rail pencil; simplicial CHOLMOD, cached
///                       factorizations, compression once at the end), exact residual off;
///   LowRankRailExact/n  the same plus the exact residual of the returned Z inside the timed
///                       solve (what `covprop lyap --factor` does and reports);
///   LowRankRailPlain/n  the in-binary baseline: what a plain LR-ADI does (UMFPACK LU, 16
///                       log-spaced real shifts over the Ritz range, no factorization reuse
///                       beyond one per iteration, no compression) -- the shape of the SciPy
///                       reference of issue 5 (2.9 s at 20209, 23 s at 79841 on the 2-core box).
/// The timed solve skips the exact residual (options.exact_residual = false); it is computed
/// once afterwards (QR of [A Z, E Z, B]) and reported as `residual`, with its own time
/// `verify_s`. `peak_rss_MB` is getrusage's maximum resident set of the whole process so far.

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>

#include <benchmark/benchmark.h>

#include "covprop/core/matrix_market.hpp"
#include "covprop/solvers/low_rank.hpp"

namespace covprop::bench {
namespace {

namespace fs = std::filesystem;

struct RailModel {
  bool found = false;
  SparseMatrix A, E;
  Matrix B;
};

fs::path RailDir() {
  if (const char* env = std::getenv("COVPROP_RAIL_DIR")) return env;
  const fs::path here = fs::path(__FILE__).parent_path();
  for (const fs::path& p : {here / "../../shared/data/rail", fs::path("../shared/data/rail"),
                            fs::path("../../shared/data/rail")})
    if (fs::exists(p)) return p;
  return {};
}

const RailModel& Rail(int n) {
  static std::map<int, RailModel> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  RailModel& m = cache[n];
  const fs::path dir = RailDir();
  const std::string stem = "rail_" + std::to_string(n) + "_";
  if (dir.empty() || !fs::exists(dir / (stem + "A.mtx"))) return m;
  m.A = ReadMatrixMarketSparse((dir / (stem + "A.mtx")).string());
  m.E = ReadMatrixMarketSparse((dir / (stem + "E.mtx")).string());
  m.B = ReadMatrixMarket((dir / (stem + "B.mtx")).string());
  m.found = true;
  return m;
}

double PeakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // kilobytes on Linux
}

void Report(benchmark::State& state, const RailModel& m, const LowRankSummary& s,
            const Matrix& Z) {
  const auto t0 = std::chrono::steady_clock::now();
  const double res = LowRankRelativeResidual(EquationKind::kContinuous, m.A, m.B, Z, &m.E);
  state.counters["verify_s"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  state.counters["n"] = s.n;
  state.counters["rank"] = s.rank;
  state.counters["iterations"] = s.iterations;
  state.counters["columns"] = s.columns_before_compression;
  state.counters["factorizations"] = s.factorizations;
  state.counters["residual"] = res;
  state.counters["peak_rss_MB"] = PeakRssMb();
  if (s.status != Status::kSuccess || !(res <= 1e-10))
    state.SkipWithError(("not solved to 1e-10: " + s.BriefReport()).c_str());
}

void BM_LowRankRail(benchmark::State& state) {
  const RailModel& m = Rail(static_cast<int>(state.range(0)));
  if (!m.found) return state.SkipWithError("rail data not found (../shared/data/rail or $COVPROP_RAIL_DIR; docs/references.md#data)");
  LowRankOptions o;
  o.exact_residual = false;
  Matrix Z;
  LowRankSummary s;
  for (auto _ : state) s = SolveLowRankLyapunov(EquationKind::kContinuous, m.A, m.B, &Z, o, &m.E);
  state.counters["shift_s"] = s.seconds_shifts;
  state.counters["factor_s"] = s.seconds_factorization;
  state.counters["compress_s"] = s.seconds_compression;
  Report(state, m, s, Z);
}

void BM_LowRankRailExact(benchmark::State& state) {
  const RailModel& m = Rail(static_cast<int>(state.range(0)));
  if (!m.found) return state.SkipWithError("rail data not found (../shared/data/rail or $COVPROP_RAIL_DIR; docs/references.md#data)");
  Matrix Z;
  LowRankSummary s;
  for (auto _ : state) s = SolveLowRankLyapunov(EquationKind::kContinuous, m.A, m.B, &Z, {}, &m.E);
  state.counters["residual_s"] = s.seconds_residual;
  state.counters["reported_residual"] = s.relative_residual;
  state.counters["reported_rhs_residual"] = s.rhs_relative_residual;
  Report(state, m, s, Z);
}

void BM_LowRankRailPlain(benchmark::State& state) {
  const RailModel& m = Rail(static_cast<int>(state.range(0)));
  if (!m.found) return state.SkipWithError("rail data not found (../shared/data/rail or $COVPROP_RAIL_DIR; docs/references.md#data)");
  // The Ritz range from a Penzl run (not timed), then 16 log-spaced shifts over it.
  LowRankOptions probe;
  probe.max_iterations = 1;
  Matrix Zp;
  const LowRankSummary ps =
      SolveLowRankLyapunov(EquationKind::kContinuous, m.A, m.B, &Zp, probe, &m.E);
  double lo = 1e300, hi = 0;
  for (const auto& r : ps.ritz_values) {
    lo = std::min(lo, std::abs(r.real()));
    hi = std::max(hi, std::abs(r.real()));
  }
  if (!(hi > lo && lo > 0)) return state.SkipWithError("no Ritz range");
  LowRankOptions o;
  o.exact_residual = false;
  o.allow_cholesky = false;
  o.cache_factorizations = false;
  o.compress = false;
  for (int k = 0; k < 16; ++k) o.shifts.push_back(-lo * std::pow(hi / lo, k / 15.0));
  Matrix Z;
  LowRankSummary s;
  for (auto _ : state) s = SolveLowRankLyapunov(EquationKind::kContinuous, m.A, m.B, &Z, o, &m.E);
  Report(state, m, s, Z);
}

BENCHMARK(BM_LowRankRail)->Arg(1357)->Arg(5177)->Arg(20209)->Arg(79841)
    ->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_LowRankRailExact)->Arg(1357)->Arg(5177)->Arg(20209)->Arg(79841)
    ->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_LowRankRailPlain)->Arg(1357)->Arg(5177)->Arg(20209)->Arg(79841)
    ->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace covprop::bench
