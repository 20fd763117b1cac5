/// \file
/// Structure-exploiting steady state: covprop's block-triangular (BTF) solver against SLICOT
/// SB03MD and covprop's dense Bartels-Stewart on the same problems, in the same run.
///
/// Problems (deterministic):
///   ins      609 states: a damped 9-state navigation block (position, velocity, attitude
///            errors; Schuler-like, specific-force, transport-rate and earth-rate couplings)
///            driven by ten IMUs of 60 first-order Gauss-Markov sensor errors each
///            (tau = 10..1000 s log-uniform; each drives one velocity or attitude state),
///            Q diagonal. Continuous F, and discrete A = exp(F dt), dt = 0.5 s, Q dt.
///   random   block upper triangular after a random symmetric permutation, n = 300, diagonal
///            blocks of size 1-4 (2x2 complex pairs included), 10 % block coupling,
///            Q with noise on half of the blocks.
/// Cases (milliseconds): structured/<problem>/<kind>/{block, block_serial, block_residual,
/// lyapunov_auto, dense_bs, sb03md, memory_floor}. Counters: relative_residual
/// (docs/conventions.md,
/// computed here outside the timed loop with bench_support's BLAS residual), diff_vs_sb03md.
/// block: SolveLyapunovBlockTriangular (dense Eigen inputs) without its own residual (SB03MD
/// computes none); block_serial: num_threads = 1 (the full solve is serial, so this equals
/// block up to noise); block_residual: with the residual; lyapunov_auto: LyapunovSolver with
/// method auto (what `covprop lyap` runs, analysis and residual included); memory_floor: the
/// O(n^2) passes no solver given dense A, Q and returning a dense P can avoid (one read of A,
/// one of Q, P set to zero), as a floor for `block`.

#include <cmath>
#include <cstddef>
#include <map>
#include <memory>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include <unsupported/Eigen/MatrixFunctions>

#include "bench_support.hpp"
#include "slicot.hpp"
#include "covprop/solvers/block_triangular.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop::bench {
namespace {

struct StructuredProblem {
  EquationKind kind;
  Matrix A, Q;
  Matrix reference;  // SB03MD's solution
};

void MakeIns(EquationKind kind, Matrix* A, Matrix* Q) {
  const int imus = 10, per_imu = 60, n = 9 + imus * per_imu;
  *A = Matrix::Zero(n, n);
  *Q = Matrix::Zero(n, n);
  for (int a = 0; a < 3; ++a) {
    (*A)(a, a) = -0.01;
    (*A)(a, 3 + a) = 1.0;
    (*A)(3 + a, a) = -1.5e-3;
    (*A)(3 + a, 3 + a) = -0.02;
    (*A)(3 + a, 6 + (a + 1) % 3) = 9.8;
    (*A)(6 + a, 3 + (a + 2) % 3) = -0.1;
    (*A)(6 + a, 6 + a) = -0.05;
    (*A)(6 + a, 6 + (a + 1) % 3) = 7.3e-5;
    (*A)(6 + (a + 1) % 3, 6 + a) = -7.3e-5;
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int s = 9; s < n; ++s) {
    const double tau = 10.0 * std::pow(100.0, u(rng));
    (*A)(s, s) = -1.0 / tau;
    (*Q)(s, s) = 2.0 * 1e-4 / tau;
    (*A)(3 + (s % 6), s) = 0.1 * (0.5 + u(rng));
  }
  for (int a = 0; a < 9; ++a) (*Q)(a, a) = 1e-6;
  if (kind == EquationKind::kDiscrete) {
    *A = (0.5 * *A).exp();  // structure preserved: exact zeros stay zero
    *Q *= 0.5;
  }
}

void MakeRandom(EquationKind kind, int n_target, Matrix* A, Matrix* Q) {
  std::mt19937 rng(2024);
  std::uniform_int_distribution<int> size_dist(1, 4);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<int> start{0};
  while (start.back() < n_target) start.push_back(start.back() + size_dist(rng));
  const int n = start.back(), K = static_cast<int>(start.size()) - 1;
  Matrix B = Matrix::Zero(n, n), G = Matrix::Zero(n, n);
  for (int b = 0; b < K; ++b) {
    const int m = start[b + 1] - start[b];
    Matrix D(m, m);
    for (int c = 0; c < m; ++c)
      for (int r = 0; r < m; ++r) D(r, c) = g(rng) / std::sqrt(static_cast<double>(m));
    if (kind == EquationKind::kContinuous) {
      D.diagonal().array() -= D.eigenvalues().real().maxCoeff() + 0.3 + u(rng);
    } else {
      D *= (0.3 + 0.6 * u(rng)) / std::max(D.eigenvalues().cwiseAbs().maxCoeff(), 1e-3);
    }
    B.block(start[b], start[b], m, m) = D;
    for (int c = b + 1; c < K; ++c)
      if (u(rng) < 0.1)
        for (int cc = start[c]; cc < start[c + 1]; ++cc)
          for (int r = start[b]; r < start[b + 1]; ++r)
            B(r, cc) = (kind == EquationKind::kContinuous ? 0.5 : 0.1) * g(rng);
    if (u(rng) < 0.5)
      for (int c = start[b]; c < start[b + 1]; ++c)
        for (int r = start[b]; r < start[b + 1]; ++r) G(r, c) = g(rng);
  }
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  const Matrix QQ = G * G.transpose();
  const Matrix Qs = 0.5 * (QQ + QQ.transpose());
  A->resize(n, n);
  Q->resize(n, n);
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < n; ++r) (*A)(r, c) = B(perm[r], perm[c]), (*Q)(r, c) = Qs(perm[r], perm[c]);
}

struct Sb03mdResult {
  Matrix P;
  int info = 0;
};

Sb03mdResult RunSb03mdOnce(EquationKind kind, const Matrix& A, const Matrix& Q,
                           std::vector<double>* dwork, std::vector<int>* iwork) {
  const int n = static_cast<int>(A.rows());
  const char dico = kind == EquationKind::kContinuous ? 'C' : 'D', job = 'X', fact = 'N',
             trana = 'T';
  Matrix a = A, u(n, n), c = -Q;
  std::vector<double> wr(n), wi(n);
  const int ldwork = static_cast<int>(dwork->size());
  double scale = 1, sep = 0, ferr = 0;
  Sb03mdResult out;
  sb03md_(&dico, &job, &fact, &trana, &n, a.data(), &n, u.data(), &n, c.data(), &n, &scale, &sep,
          &ferr, wr.data(), wi.data(), iwork->data(), dwork->data(), &ldwork, &out.info, 1, 1, 1,
          1);
  out.P = c / scale;
  return out;
}

const StructuredProblem& GetStructured(const std::string& name, EquationKind kind) {
  static std::map<std::string, std::unique_ptr<StructuredProblem>> cache;
  const std::string key = name + "/" + KindName(kind);
  auto& slot = cache[key];
  if (slot) return *slot;
  auto p = std::make_unique<StructuredProblem>();
  p->kind = kind;
  if (name == "ins") MakeIns(kind, &p->A, &p->Q);
  else MakeRandom(kind, 300, &p->A, &p->Q);
  const int n = static_cast<int>(p->A.rows());
  std::vector<double> dwork(2 * n * n + 3 * n + 64 * n);
  std::vector<int> iwork(n * n);
  const Sb03mdResult ref = RunSb03mdOnce(kind, p->A, p->Q, &dwork, &iwork);
  if (ref.info != 0) Fail("SB03MD failed on structured/" + key);
  const double res = ContractResidual(kind, p->A, p->Q, ref.P);
  if (!(res <= kResidualSanityLimit)) Fail("SB03MD residual too large on structured/" + key);
  p->reference = ref.P;
  slot = std::move(p);
  return *slot;
}

void Record(benchmark::State& state, const StructuredProblem& p, const Matrix& P) {
  state.counters["relative_residual"] = ContractResidual(p.kind, p.A, p.Q, P);
  state.counters["diff_vs_sb03md"] = (P - p.reference).norm() / p.reference.norm();
  state.counters["n"] = static_cast<double>(p.A.rows());
}

enum class Case { kBlock, kBlockSerial, kBlockResidual, kAuto, kDense, kSb03md, kFloor };

// One read of each input and a zeroed output: the dense-I/O floor of any solver.
void MemoryFloor(const Matrix& A, const Matrix& Q, Matrix* P) {
  double m = A.cwiseAbs().maxCoeff() + Q.cwiseAbs().maxCoeff();  // vectorized reads
  benchmark::DoNotOptimize(m);
  P->setZero(A.rows(), A.cols());
}

void RunStructured(benchmark::State& state, const std::string& name, EquationKind kind,
                   Case which) {
  const StructuredProblem& p = GetStructured(name, kind);
  const int n = static_cast<int>(p.A.rows());
  Matrix P;
  if (which == Case::kFloor) {
    for (auto _ : state) {
      MemoryFloor(p.A, p.Q, &P);
      benchmark::DoNotOptimize(P.data());
    }
    state.counters["n"] = static_cast<double>(n);
    return;
  }
  if (which == Case::kSb03md) {
    std::vector<double> dwork(2 * n * n + 3 * n + 64 * n);
    std::vector<int> iwork(n * n);
    for (auto _ : state) {
      Sb03mdResult r = RunSb03mdOnce(kind, p.A, p.Q, &dwork, &iwork);
      benchmark::DoNotOptimize(r.P.data());
      P = std::move(r.P);
    }
  } else if (which == Case::kDense || which == Case::kAuto) {
    LyapunovOptions o;
    o.method = which == Case::kDense ? LyapunovMethod::kBartelsStewart : LyapunovMethod::kAuto;
    LyapunovSummary s;
    for (auto _ : state) {
      s = SolveLyapunov(kind, p.A, p.Q, &P, o);
      benchmark::DoNotOptimize(P.data());
    }
    if (s.status != Status::kSuccess) state.SkipWithError(s.message.c_str());
    state.SetLabel(ToString(s.method));
  } else {
    BlockTriangularOptions o;
    o.num_threads = which == Case::kBlockSerial ? 1 : 0;
    o.compute_residual = which == Case::kBlockResidual;
    LyapunovSummary s;
    for (auto _ : state) {
      s = SolveLyapunovBlockTriangular(kind, p.A, p.Q, &P, o);
      benchmark::DoNotOptimize(P.data());
    }
    if (s.status != Status::kSuccess) state.SkipWithError(s.message.c_str());
    state.counters["blocks"] = AnalyzeBlockStructure(p.A).num_blocks();
  }
  Record(state, p, P);
}

int RegisterAll() {
  const struct {
    Case c;
    const char* name;
  } cases[] = {{Case::kBlock, "block"},          {Case::kBlockSerial, "block_serial"},
               {Case::kBlockResidual, "block_residual"}, {Case::kAuto, "lyapunov_auto"},
               {Case::kDense, "dense_bs"},       {Case::kSb03md, "sb03md"},
               {Case::kFloor, "memory_floor"}};
  for (const char* problem : {"ins", "random"})
    for (EquationKind kind : {EquationKind::kContinuous, EquationKind::kDiscrete})
      for (const auto& c : cases) {
        const std::string name =
            std::string("structured/") + problem + "/" + KindName(kind) + "/" + c.name;
        const std::string pname = problem;
        const Case which = c.c;
        benchmark::RegisterBenchmark(name.c_str(), [pname, kind, which](benchmark::State& s) {
          RunStructured(s, pname, kind, which);
        })->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
      }
  return 0;
}

const int registered = RegisterAll();

}  // namespace
}  // namespace covprop::bench
