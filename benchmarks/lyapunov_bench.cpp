/// \file
/// covprop-bench: covprop's dense Lyapunov/Stein methods against SLICOT SB03MD, with LAPACK
/// dgees and BLAS dgemm as context, on identical deterministic problems (bench_support.hpp).
///
/// Cases (milliseconds; real_time is wall clock, cpu_time the whole process's CPU time; n = 50
/// ... 1000 by default, 2000 too with --max-n=2000; capped by --max-n=N or COVPROP_BENCH_MAX_N):
///   covprop/<kind>/<method>/equal/n:N     refinement_steps = 0, estimate_condition = 0,
///                                         compute_residual = false: the same work as SB03MD
///                                         with JOB='X' (solution only), and the same memory
///                                         conditions: SB03MD's workspace is allocated once
///                                         outside the timed loop, so one LyapunovSolver (which
///                                         owns its workspace) does compute() + solve() each
///                                         iteration
///   covprop/<kind>/<method>/defaults/n:N  the library's default options (what `covprop lyap`
///   does),
///                                         one-shot SolveLyapunov per iteration (fresh memory)
///   covprop_phase/<kind>/compute|solve    LyapunovSolver::compute (Schur, analysis) and solve
///                                         (given the factorization), bartels-stewart, equal work
///   covprop_phase/<kind>/bartels-stewart/triangular
///                                         the quasi-triangular kernel alone (no transformations)
///   stream/triad                          memory bandwidth (reference_bench.cpp)
///   sb03md, sb03md_sep, sb03md_fact_f, sb03od, lapack_trsyl, dgees, dgemm
///                                         the reference cases (reference_bench.cpp)
///   discretize/..., propagate/...         Van Loan and dense propagation (dynamics_bench.cpp)
/// Counters: relative_residual (docs/conventions.md, recomputed here with BLAS, not the library's
/// own
/// number), reported_residual (the library's), iterations, refinement_steps, library_seconds
/// (LyapunovSummary::seconds), diff_vs_sb03md (||P - P_sb03md||_F / ||P_sb03md||_F),
/// nominal_flops (NominalLyapunovFlops(n) = 33 n^3 per solve over the time: nominal GFLOP/s).
/// Ratios against SB03MD are formed from one run's JSON by scripts/bench.

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "covprop/solvers/internal/schur.hpp"
#include "covprop/solvers/internal/triangular.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop::bench {
namespace {

struct MethodCase {
  LyapunovMethod method;
  const char* name;      // as the command-line tool spells it
  bool continuous_only;  // the sign function treats stable continuous problems only
  bool factor;           // benchmark the factor solve (Q = B B^T, P = L L^T)
};

constexpr MethodCase kMethods[] = {
    {LyapunovMethod::kBartelsStewart, "bartels-stewart", false, false},
    {LyapunovMethod::kHammarling, "hammarling", false, true},
    {LyapunovMethod::kSmith, "smith", false, false},
    {LyapunovMethod::kDoubling, "doubling", false, false},
    {LyapunovMethod::kSign, "sign", true, false},
    {LyapunovMethod::kAuto, "auto", false, false},
};

// 2000 only when asked for (--max-n=2000): the default cap is 1000.
const std::vector<int> kAllSizes = {50, 100, 200, 500, 1000, 2000};

LyapunovOptions MakeOptions(LyapunovMethod method, bool equal_work) {
  LyapunovOptions options;
  options.method = method;
  if (equal_work) {
    // SB03MD with JOB='X' neither refines, nor estimates a condition number, nor computes a
    // residual (the benchmark recomputes the residual of every solution outside the timing).
    options.refinement_steps = 0;
    options.estimate_condition = 0;
    options.compute_residual = false;
  }
  return options;
}

/// Counters shared by every covprop case, from the last solve's P and summary.
void ReportSolution(benchmark::State& state, EquationKind kind, const Problem& problem,
                    const Matrix& P, const LyapunovSummary& summary) {
  const double residual = ContractResidual(kind, problem.A, problem.Q, P);
  const Matrix& reference = ReferenceSolution(kind, problem.n);
  state.counters["relative_residual"] = residual;
  // NaN when the library was asked not to compute it (equal work); JSON has no NaN.
  if (std::isfinite(summary.relative_residual))
    state.counters["reported_residual"] = summary.relative_residual;
  state.counters["iterations"] = summary.iterations;
  state.counters["refinement_steps"] = summary.refinement_steps;
  state.counters["library_seconds"] = summary.seconds;
  state.counters["diff_vs_sb03md"] = (P - reference).norm() / reference.norm();
  SetNominalFlops(state, problem.n);
  std::string label = std::string("used=") + ToString(summary.method);
  if (!(residual <= kResidualSanityLimit)) label += " RESIDUAL-ABOVE-1e-10";
  state.SetLabel(label);
}

void RunCovprop(benchmark::State& state, EquationKind kind, MethodCase method, bool equal_work) {
  const int n = static_cast<int>(state.range(0));
  const Problem& problem = GetProblem(kind, n);
  const LyapunovOptions options = MakeOptions(method.method, equal_work);
  Matrix P;
  Matrix L;
  LyapunovSummary summary;
  try {
    LyapunovSolver reused(kind, options);  // equal work: workspace kept, as SB03MD's
    for (auto _ : state) {
      if (equal_work && !method.factor) {
        reused.compute(problem.A);
        reused.solve(problem.Q, &P);
        summary = reused.summary();
        benchmark::DoNotOptimize(P.data());
      } else if (method.factor) {
        // The whole factor pipeline, Schur form included, as SB03MD does it.
        LyapunovSolver solver(kind, options);
        solver.compute(problem.A);
        solver.solveFactor(problem.B, &L);
        summary = solver.summary();
        benchmark::DoNotOptimize(L.data());
      } else {
        summary = SolveLyapunov(kind, problem.A, problem.Q, &P, options);
        benchmark::DoNotOptimize(P.data());
      }
      benchmark::ClobberMemory();
      if (summary.status != Status::kSuccess) break;
    }
  } catch (const std::exception& error) {
    state.SkipWithError((std::string("exception: ") + error.what()).c_str());
    return;
  }
  if (summary.status != Status::kSuccess) {
    state.SkipWithError(
        (std::string(ToString(summary.status)) + ": " + summary.message).c_str());
    return;
  }
  if (method.factor) P = MultiplyABt(L, L);
  ReportSolution(state, kind, problem, P, summary);
}

/// The two phases of a Bartels-Stewart solve, to see where the time goes: compute() (real Schur
/// form and spectrum analysis; compare with dgees) and solve() (transformation, quasi-triangular
/// solve, back-transformation, residual; compare with sb03md_fact_f).
void RunPhase(benchmark::State& state, EquationKind kind, bool solve_phase) {
  const int n = static_cast<int>(state.range(0));
  const Problem& problem = GetProblem(kind, n);
  const LyapunovOptions options = MakeOptions(LyapunovMethod::kBartelsStewart, true);
  Matrix P;
  try {
    LyapunovSolver solver(kind, options);
    if (solve_phase) {
      solver.compute(problem.A);
      if (solver.info() != Status::kSuccess) {
        state.SkipWithError(("compute: " + solver.summary().message).c_str());
        return;
      }
      for (auto _ : state) {
        solver.solve(problem.Q, &P);
        benchmark::DoNotOptimize(P.data());
        benchmark::ClobberMemory();
      }
    } else {
      for (auto _ : state) {
        solver.compute(problem.A);
        benchmark::ClobberMemory();
      }
      solver.solve(problem.Q, &P);
    }
    if (solver.info() != Status::kSuccess) {
      state.SkipWithError((std::string(ToString(solver.info())) + ": " +
                           solver.summary().message).c_str());
      return;
    }
    ReportSolution(state, kind, problem, P, solver.summary());
  } catch (const std::exception& error) {
    state.SkipWithError((std::string("exception: ") + error.what()).c_str());
  }
}

/// The quasi-triangular phase alone: T X + X T^T = C (continuous) or T X T^T - X = C
/// (discrete) with T the real Schur form of the problem's matrix and C = -U^T Q U, solved by
/// the library's recursive kernel (internal::SolveLyapunovTriangular / SolveSteinTriangular,
/// symmetric). This is the phase of the goal "quasi-triangular phase at most 3 dgemm at
/// n = 1000"; the report divides its time by dgemm/n of the same run. The per-iteration copy of
/// C is O(n^2).
/// Counter relative_residual: the contract residual of P = U X U^T against the original problem
/// (so a wrong kernel cannot report a time without a large residual beside it).
void RunTriangularPhase(benchmark::State& state, EquationKind kind) {
  const int n = static_cast<int>(state.range(0));
  const Problem& problem = GetProblem(kind, n);
  internal::RealSchurForm schur;
  std::string error;
  if (!internal::ComputeRealSchur(problem.A, &schur, &error)) {
    state.SkipWithError(("Schur form: " + error).c_str());
    return;
  }
  const Matrix UtQU = schur.U.transpose() * problem.Q * schur.U;
  const Matrix C0 = -0.5 * (UtQU + UtQU.transpose());
  Matrix X(n, n);
  for (auto _ : state) {
    X = C0;
    if (kind == EquationKind::kContinuous) {
      internal::SolveLyapunovTriangular(schur.T, X, true);
    } else {
      internal::SolveSteinTriangular(schur.T, X, true);
    }
    benchmark::DoNotOptimize(X.data());
    benchmark::ClobberMemory();
  }
  // symmetric = true promises only the upper triangle; take the symmetric matrix it stands for.
  const Matrix Xs = X.triangularView<Eigen::Upper>().toDenseMatrix() +
                    X.triangularView<Eigen::StrictlyUpper>().toDenseMatrix().transpose();
  const Matrix P = schur.U * Xs * schur.U.transpose();
  const double residual = ContractResidual(kind, problem.A, problem.Q, P);
  state.counters["relative_residual"] = residual;
  if (!(residual <= kResidualSanityLimit)) state.SetLabel("RESIDUAL-ABOVE-1e-10");
}

void RegisterCovpropBenchmarks(const std::vector<int>& sizes) {
  for (EquationKind kind : {EquationKind::kContinuous, EquationKind::kDiscrete}) {
    const std::string k = KindName(kind);
    for (const MethodCase& method : kMethods) {
      if (method.continuous_only && kind != EquationKind::kContinuous) continue;
      for (bool equal_work : {true, false}) {
        const std::string name = "covprop/" + k + "/" + method.name + "/" +
                                 (equal_work ? "equal" : "defaults");
        Configure(benchmark::RegisterBenchmark(
                      name.c_str(),
                      [kind, method, equal_work](benchmark::State& s) {
                        RunCovprop(s, kind, method, equal_work);
                      }),
                  sizes);
      }
    }
    for (bool solve_phase : {false, true}) {
      const std::string name =
          "covprop_phase/" + k + "/bartels-stewart/" + (solve_phase ? "solve" : "compute");
      Configure(benchmark::RegisterBenchmark(
                    name.c_str(),
                    [kind, solve_phase](benchmark::State& s) { RunPhase(s, kind, solve_phase); }),
                sizes);
    }
    Configure(benchmark::RegisterBenchmark(
                  ("covprop_phase/" + k + "/bartels-stewart/triangular").c_str(),
                  [kind](benchmark::State& s) { RunTriangularPhase(s, kind); }),
              sizes);
  }
}

/// Parses a size cap; false unless the whole text is a number >= 1.
bool ParseMaxN(const char* text, int* value) {
  if (text == nullptr || *text == '\0') return false;
  errno = 0;
  char* end = nullptr;
  const long parsed = std::strtol(text, &end, 10);
  if (errno != 0 || *end != '\0' || parsed < 1 || parsed > 1000000) return false;
  *value = static_cast<int>(parsed);
  return true;
}

}  // namespace
}  // namespace covprop::bench

int main(int argc, char** argv) {
  using namespace covprop::bench;
  // Size cap: --max-n=N (or --max_n=N) beats COVPROP_BENCH_MAX_N beats 1000. The flag is ours,
  // so it is removed before Google Benchmark sees the arguments.
  int max_n = 1000;
  if (const char* env = std::getenv("COVPROP_BENCH_MAX_N"); env != nullptr && *env != '\0') {
    if (!ParseMaxN(env, &max_n)) {
      std::fprintf(stderr, "covprop-bench: COVPROP_BENCH_MAX_N='%s' is not a whole number >= 1\n",
                   env);
      return 2;
    }
  }
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    const char* arg = argv[i];
    const char* value = nullptr;
    if (std::strncmp(arg, "--max-n=", 8) == 0 || std::strncmp(arg, "--max_n=", 8) == 0) {
      value = arg + 8;
    } else if (std::strcmp(arg, "--max-n") == 0 || std::strcmp(arg, "--max_n") == 0) {
      value = i + 1 < argc ? argv[++i] : "";
    } else {
      argv[kept++] = argv[i];
      continue;
    }
    if (!ParseMaxN(value, &max_n)) {
      std::fprintf(stderr, "covprop-bench: --max-n needs a whole number >= 1, got '%s'\n", value);
      return 2;
    }
  }
  argc = kept;
  argv[argc] = nullptr;

  std::vector<int> sizes;
  for (int n : kAllSizes) {
    if (n <= max_n) sizes.push_back(n);
  }
  if (sizes.empty()) {
    std::fprintf(stderr, "covprop-bench: --max-n=%d leaves no size (smallest is %d)\n", max_n,
                 kAllSizes.front());
    return 2;
  }
  std::string size_list;
  for (int n : sizes) {
    if (!size_list.empty()) size_list += ',';
    size_list += std::to_string(n);
  }
  benchmark::AddCustomContext("covprop_sizes", size_list);
  benchmark::AddCustomContext("blas_threads", std::to_string(BlasThreads()));

  // Reference cases first: SB03MD's verification then fails (and aborts) before anything else.
  RegisterReferenceBenchmarks(sizes);
  RegisterCovpropBenchmarks(sizes);
  RegisterDynamicsBenchmarks(max_n);

  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
