#pragma once
/// \file
/// Shared pieces of covprop-bench: the deterministic test problems, the docs/conventions.md
/// residuals
/// (computed here, independently of the library), and the reference (SLICOT/LAPACK/BLAS) cases.
///
/// Test problems, generated once per (kind, n) from fixed seeds and cached:
///   continuous  F = G / sqrt(n) - 1.5 I,                 G_ij ~ N(0, 1)
///   discrete    A = G / sqrt(n) scaled to spectral radius 0.9
///   both        Q = B B^T,  B = H / sqrt(n),             H_ij ~ N(0, 1)
/// The normal deviates come from std::mt19937_64 (bit-exact everywhere) through our own
/// Box-Muller transform, because std::normal_distribution differs between standard libraries.

#include <cstdint>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "covprop/core/types.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop::bench {

/// One benchmark problem: A (F or Phi), B and Q = B B^T.
struct Problem {
  EquationKind kind = EquationKind::kContinuous;
  int n = 0;
  Matrix A;
  Matrix B;
  Matrix Q;
};

/// The cached problem of this kind and size (generated on first use).
const Problem& GetProblem(EquationKind kind, int n);

/// Relative residual of docs/conventions.md, with BLAS products:
///   continuous ||A P + P A^T + Q||_F / (2 ||A||_F ||P||_F + ||Q||_F),
///   discrete   ||A P A^T - P + Q||_F / (||A||_F^2 ||P||_F + ||P||_F + ||Q||_F).
double ContractResidual(EquationKind kind, const Matrix& A, const Matrix& Q, const Matrix& P);

/// SB03MD's solution of the cached problem, verified (contract residual <= the limit below) on
/// first use; aborts the run when SB03MD fails or its residual is large.
const Matrix& ReferenceSolution(EquationKind kind, int n);

/// X Y^T with dgemm (square matrices).
Matrix MultiplyABt(const Matrix& X, const Matrix& Y);

/// op(X) op(Y) with dgemm (square n x n; trans 'N' or 'T').
Matrix Gemm(char trans_x, char trans_y, const Matrix& X, const Matrix& Y);

/// n x n matrix of N(0,1)/sqrt(n) entries from the reproducible normal stream of this seed.
Matrix RandomScaled(int n, std::uint64_t seed);

/// Nominal flop count of one dense Schur-based Lyapunov/Stein solve: 25 n^3 for the real Schur
/// form with vectors plus 8 n^3 for transformation, triangular solve and back-transformation.
/// Nominal, not counted: it only puts the dense cases on one GFLOP/s scale.
inline double NominalLyapunovFlops(int n) {
  return 33.0 * static_cast<double>(n) * n * n;
}

/// Sets the "nominal_flops" rate counter (NominalLyapunovFlops per iteration; Google Benchmark
/// divides by the measured time, so the JSON value is in flop/s).
void SetNominalFlops(benchmark::State& state, int n);

/// A residual above this means the solution (or our use of a reference routine) is wrong.
inline constexpr double kResidualSanityLimit = 1e-10;

/// Prints "covprop-bench: <message>" on stderr and exits with status 1.
[[noreturn]] void Fail(const std::string& message);

/// "continuous" / "discrete".
std::string KindName(EquationKind kind);

/// Adds the sizes as Arg(n) with the settings every case shares (milliseconds; wall time decides
/// the iteration count; cpu_time is the whole process, BLAS and TBB workers included, which is
/// the steadier number on a shared machine).
benchmark::internal::Benchmark* Configure(benchmark::internal::Benchmark* b,
                                          const std::vector<int>& sizes);

/// Registers the reference cases for every size: sb03md, sb03md_sep, sb03md_fact_f, sb03od,
/// lapack_trsyl, dgees, dgemm; and once stream/triad (memory bandwidth, bytes/s counter).
void RegisterReferenceBenchmarks(const std::vector<int>& sizes);

/// Registers the discretization (covprop::Discretize, Van Loan) and dense propagation
/// (covprop::Propagate against a plain Eigen P = Phi P Phi^T + Qd) cases at the state counts
/// of kDynamicsSizes that max_n allows (see dynamics_bench.cpp).
void RegisterDynamicsBenchmarks(int max_n);

/// Number of OpenBLAS threads (0 when the BLAS is not OpenBLAS).
int BlasThreads();

}  // namespace covprop::bench
