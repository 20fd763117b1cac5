/// \file
/// covprop's dense Riccati methods (docs/riccati.md) against SLICOT SB02OD, at n = 100, 200, 500
/// (capped by COVPROP_BENCH_MAX_N) with p = n/10 measurements; the docs/conventions.md residual
/// of both beside the times.
///
/// Problems (fixed seeds, partly unstable open loop, detectable and stabilizable):
///   continuous  F = G / sqrt(n) - 0.5 I      discrete  A = 1.05 G / sqrt(n)
///   both        C = H (p x n, N(0, 1)),  Q = B B^T (B = K / sqrt(n)),  R = I
/// SB02OD solves the regulator equation; the filter equation is its dual: A -> A^T, B = C^T,
/// L = S = 0. Its solution is checked against the contract residual once, in set-up.
///
/// With COVPROP_BENCH_RICCATI_DIR set, each problem is also written there as Matrix Market
/// (riccati_<kind>_<n>_{A,C,Q,R}.mtx) for the SciPy baseline (scripts/bench --riccati-baselines).
///
/// Low rank: `riccati/low-rank/rail1357` times RADI (SolveLowRankRiccati, the defaults of
/// `covprop riccati continuous ... --b`, exact residual included) on the Oberwolfach rail model
/// n = 1357 (A, B, C, E; R = I), and in the same iterations the low-rank Lyapunov solve of the
/// same model (SolveLowRankLyapunov, the defaults of `covprop lyap continuous ... --b`) as the
/// baseline: counters `lyap_s`, `ratio` (RADI time / Lyapunov time), `relative_residual`. The
/// rail files are not in the repository (docs/references.md#data): looked for in
/// $COVPROP_RAIL_DIR or ../shared/data/rail; the case is skipped with an error without them.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "slicot.hpp"
#include "covprop/core/matrix_market.hpp"
#include "covprop/solvers/low_rank.hpp"
#include "covprop/solvers/low_rank_riccati.hpp"
#include "covprop/solvers/riccati.hpp"

namespace covprop::bench {
namespace {

struct RiccatiProblem {
  Matrix A, C, Q, R;
};

const RiccatiProblem& GetRiccatiProblem(EquationKind kind, int n) {
  static std::map<std::pair<int, int>, RiccatiProblem> cache;
  auto [it, fresh] = cache.try_emplace({static_cast<int>(kind), n});
  RiccatiProblem& pr = it->second;
  if (!fresh) return pr;
  const int p = std::max(1, n / 10);
  const bool cont = kind == EquationKind::kContinuous;
  pr.A = RandomScaled(n, cont ? 601 : 611);
  if (cont) pr.A.diagonal().array() -= 0.5;
  else pr.A *= 1.05;
  pr.C = RandomScaled(n, cont ? 602 : 612).topRows(p) * std::sqrt(static_cast<double>(n));
  const Matrix B = RandomScaled(n, cont ? 603 : 613);
  pr.Q = B * B.transpose();
  pr.Q = (0.5 * (pr.Q + pr.Q.transpose())).eval();
  pr.R = Matrix::Identity(p, p);
  // The SciPy baseline (benchmarks/scipy_riccati.py dense) solves the same problems.
  if (const char* dir = std::getenv("COVPROP_BENCH_RICCATI_DIR"); dir && *dir) {
    const std::string stem = std::string(dir) + "/riccati_" + KindName(kind) + "_" +
                             std::to_string(n) + "_";
    WriteMatrixMarket(stem + "A.mtx", pr.A);
    WriteMatrixMarket(stem + "C.mtx", pr.C);
    WriteMatrixMarket(stem + "Q.mtx", pr.Q);
    WriteMatrixMarket(stem + "R.mtx", pr.R);
  }
  return pr;
}

// SB02OD on the dual (regulator) problem; aborts the run on failure.
Matrix CallSb02od(EquationKind kind, const RiccatiProblem& pr) {
  const int n = static_cast<int>(pr.A.rows()), m = static_cast<int>(pr.C.rows()), p = 0;
  const int nn = 2 * n, nnm = nn + m, one = 1;
  const Matrix A = pr.A.transpose(), B = pr.C.transpose();
  Matrix X(n, n), S(nnm, nnm), T(nnm, nn), U(nn, nn);
  std::vector<double> alfar(nn), alfai(nn), beta(nn);
  std::vector<int> iwork(std::max({1, m, nn})), bwork(nn);
  const int ldwork = std::max({7 * (nn + 1) + 16, 16 * n, nnm, 3 * m}) + 64 * nnm;
  std::vector<double> dwork(ldwork);
  double rcond = 0.0, dummy = 0.0, tol = 0.0;
  int info = 0;
  const char dico = kind == EquationKind::kContinuous ? 'C' : 'D';
  sb02od_(&dico, "B", "N", "U", "Z", "S", &n, &m, &p, A.data(), &n, B.data(), &n, pr.Q.data(),
          &n, pr.R.data(), &m, &dummy, &one, &rcond, X.data(), &n, alfar.data(), alfai.data(),
          beta.data(), S.data(), &nnm, T.data(), &nnm, U.data(), &nn, &tol, iwork.data(),
          dwork.data(), &ldwork, bwork.data(), &info, 1, 1, 1, 1, 1, 1);
  if (info != 0) Fail("SB02OD info " + std::to_string(info) + " at n = " + std::to_string(n));
  return 0.5 * (X + X.transpose());
}

double Residual(EquationKind kind, const RiccatiProblem& pr, const Matrix& P) {
  return RiccatiRelativeResidual(kind, pr.A, pr.C, pr.Q, pr.R, P);
}

const Matrix& VerifiedSb02od(EquationKind kind, int n) {
  static std::map<std::pair<int, int>, Matrix> cache;
  auto [it, fresh] = cache.try_emplace({static_cast<int>(kind), n});
  if (fresh) {
    const RiccatiProblem& pr = GetRiccatiProblem(kind, n);
    it->second = CallSb02od(kind, pr);
    const double r = Residual(kind, pr, it->second);
    if (!(r <= kResidualSanityLimit))
      Fail("SB02OD residual " + std::to_string(r) + ": the dual mapping is wrong");
  }
  return it->second;
}

void RunSb02od(benchmark::State& state, EquationKind kind) {
  const int n = static_cast<int>(state.range(0));
  const RiccatiProblem& pr = GetRiccatiProblem(kind, n);
  VerifiedSb02od(kind, n);
  Matrix P;
  for (auto _ : state) {
    P = CallSb02od(kind, pr);
    benchmark::DoNotOptimize(P.data());
  }
  state.counters["relative_residual"] = Residual(kind, pr, P);
}

void RunCovprop(benchmark::State& state, EquationKind kind, RiccatiMethod method) {
  const int n = static_cast<int>(state.range(0));
  const RiccatiProblem& pr = GetRiccatiProblem(kind, n);
  const Matrix& reference = VerifiedSb02od(kind, n);
  RiccatiOptions options;
  options.method = method;
  Matrix P;
  RiccatiSummary s;
  for (auto _ : state) {
    s = SolveRiccati(kind, pr.A, pr.C, pr.Q, pr.R, &P, options);
    benchmark::DoNotOptimize(P.data());
  }
  if (s.status != Status::kSuccess) {
    state.SkipWithError(s.message.c_str());
    return;
  }
  state.counters["relative_residual"] = Residual(kind, pr, P);
  state.counters["summary_residual"] = s.relative_residual;
  state.counters["iterations"] = s.iterations;
  state.counters["refinement_steps"] = s.refinement_steps;
  state.counters["diff_vs_sb02od"] = (P - reference).norm() / reference.norm();
}

struct RailFilter {
  bool found = false;
  SparseMatrix A, E;
  Matrix B, C, R;
};

const RailFilter& Rail1357() {
  static const RailFilter rail = [] {
    namespace fs = std::filesystem;
    RailFilter r;
    fs::path dir;
    if (const char* env = std::getenv("COVPROP_RAIL_DIR")) dir = env;
    const fs::path here = fs::path(__FILE__).parent_path();
    for (const fs::path& p : {here / "../../shared/data/rail", fs::path("../shared/data/rail")})
      if (dir.empty() && fs::exists(p)) dir = p;
    if (dir.empty() || !fs::exists(dir / "rail_1357_C.mtx")) return r;
    r.A = ReadMatrixMarketSparse((dir / "rail_1357_A.mtx").string());
    r.E = ReadMatrixMarketSparse((dir / "rail_1357_E.mtx").string());
    r.B = ReadMatrixMarket((dir / "rail_1357_B.mtx").string());
    r.C = ReadMatrixMarket((dir / "rail_1357_C.mtx").string());
    r.R = Matrix::Identity(r.C.rows(), r.C.rows());
    r.found = true;
    return r;
  }();
  return rail;
}

void RunLowRankRail(benchmark::State& state) {
  const RailFilter& m = Rail1357();
  if (!m.found)
    return state.SkipWithError(
        "rail data not found ($COVPROP_RAIL_DIR or ../shared/data/rail; docs/references.md#data)");
  using Clock = std::chrono::steady_clock;
  Matrix Z, Zl;
  LowRankRiccatiSummary s;
  LowRankSummary l;
  double lyap = 0.0, radi = 0.0;
  for (auto _ : state) {
    auto t0 = Clock::now();
    l = SolveLowRankLyapunov(EquationKind::kContinuous, m.A, m.B, &Zl, {}, &m.E);
    lyap += std::chrono::duration<double>(Clock::now() - t0).count();
    t0 = Clock::now();
    s = SolveLowRankRiccati(EquationKind::kContinuous, m.A, m.B, m.C, m.R, &Z, {}, &m.E);
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    radi += t;
    state.SetIterationTime(t);
  }
  if (s.status != Status::kSuccess || l.status != Status::kSuccess)
    return state.SkipWithError((s.BriefReport() + "; " + l.BriefReport()).c_str());
  const double k = static_cast<double>(state.iterations());
  state.counters["lyap_s"] = lyap / k;
  state.counters["ratio"] = radi / lyap;
  state.counters["relative_residual"] = s.relative_residual;
  state.counters["rank"] = s.rank;
  state.counters["iterations"] = s.iterations;
  state.counters["lyap_iterations"] = l.iterations;
}

int RegisterAll() {
  benchmark::RegisterBenchmark("riccati/low-rank/rail1357", RunLowRankRail)
      ->UseManualTime()
      ->Unit(benchmark::kMillisecond)
      ->Iterations(3);
  int max_n = 500;
  if (const char* env = std::getenv("COVPROP_BENCH_MAX_N"); env && *env) max_n = std::atoi(env);
  std::vector<int> sizes;
  for (int n : {100, 200, 500})
    if (n <= max_n) sizes.push_back(n);
  if (sizes.empty()) return 0;
  for (EquationKind kind : {EquationKind::kContinuous, EquationKind::kDiscrete}) {
    const std::string k = KindName(kind);
    Configure(benchmark::RegisterBenchmark(("riccati/" + k + "/sb02od").c_str(),
                                           [kind](benchmark::State& s) { RunSb02od(s, kind); }),
              sizes);
    for (RiccatiMethod m : {RiccatiMethod::kAuto, RiccatiMethod::kDoubling,
                            RiccatiMethod::kNewton, RiccatiMethod::kSchur})
      Configure(benchmark::RegisterBenchmark(
                    ("riccati/" + k + "/" + ToString(m)).c_str(),
                    [kind, m](benchmark::State& s) { RunCovprop(s, kind, m); }),
                sizes);
  }
  return 0;
}

const int registered = RegisterAll();

}  // namespace
}  // namespace covprop::bench
