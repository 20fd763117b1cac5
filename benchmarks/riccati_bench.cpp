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

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "covprop/solvers/riccati.hpp"

extern "C" {
// SLICOT SB02OD: CARE / DARE by the generalized Schur method on the extended pencil.
void sb02od_(const char* dico, const char* jobb, const char* fact, const char* uplo,
             const char* jobl, const char* sort, const int* n, const int* m, const int* p,
             const double* a, const int* lda, const double* b, const int* ldb, const double* q,
             const int* ldq, const double* r, const int* ldr, const double* l, const int* ldl,
             double* rcond, double* x, const int* ldx, double* alfar, double* alfai,
             double* beta, double* s, const int* lds, double* t, const int* ldt, double* u,
             const int* ldu, const double* tol, int* iwork, double* dwork, const int* ldwork,
             int* bwork, int* info, std::size_t, std::size_t, std::size_t, std::size_t,
             std::size_t, std::size_t);
}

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

int RegisterAll() {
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
