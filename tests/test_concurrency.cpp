// Independent computations on many threads at once, as a filter backend runs them: each thread's
// result must equal, bitwise, the same computation run alone (no hidden shared state in the
// library), and a per-call cancellation token stops only its own run. CI also runs this file
// under ThreadSanitizer (scripts/tsan), which reports any data race between the threads.

#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "covprop/core/cancel.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/block_propagation.hpp"
#include "covprop/solvers/discretization.hpp"
#include "covprop/solvers/filter.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "covprop/solvers/propagation.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

constexpr int kThreads = 4;

// A small INS-like model: a dense 6-state head driven by 18 diagonal sensor states.
void InsLike(unsigned seed, Matrix* Phi, Matrix* Qd) {
  const Eigen::Index h = 6, n = 24;
  *Phi = Matrix::Zero(n, n);
  Phi->topRows(h) = 0.05 * test::RandomNormal(h, n, seed);
  Phi->topLeftCorner(h, h) += Matrix::Identity(h, h) * 0.9;
  for (Eigen::Index i = h; i < n; ++i) (*Phi)(i, i) = 0.99 - 0.001 * static_cast<double>(i);
  *Qd = test::RandomPsd(n, 3, seed + 1) * 1e-3;
}

// What every thread computes: a continuous and a discrete Lyapunov solve, a discretization, a
// block-sparse propagation and a predict/update cycle, all serial inside (num_threads = 1 where
// the API has it), so the threads are the only concurrency.
struct Results {
  Matrix lyap_c, lyap_d, phi, qd, propagated, filtered;
};

Results Compute(unsigned seed) {
  Results r;
  const Matrix F = test::RandomStableContinuous(30, seed);
  const Matrix Q = test::RandomPsd(30, 4, seed + 7);
  LyapunovOptions lo;
  lo.method = LyapunovMethod::kBartelsStewart;
  lo.num_threads = 1;
  EXPECT_EQ(SolveLyapunov(EquationKind::kContinuous, F, Q, &r.lyap_c, lo).status,
            Status::kSuccess);
  const Matrix A = test::RandomStableDiscrete(30, seed + 3);
  EXPECT_EQ(SolveLyapunov(EquationKind::kDiscrete, A, Q, &r.lyap_d, lo).status, Status::kSuccess);
  const DiscretizationSummary d = Discretize(F, Matrix::Identity(30, 30), Q, 0.1);
  EXPECT_EQ(d.status, Status::kSuccess);
  r.phi = d.Phi;
  r.qd = d.Qd;

  Matrix Phi, Qd;
  InsLike(seed, &Phi, &Qd);
  BlockPropagatorOptions bo;
  bo.num_threads = 1;
  BlockPropagator kernel(BlockSparseMatrix::FromDense(Phi, DetectPartition(Phi)),
                         BlockSparseMatrix::FromDense(Qd, DetectPartition(Phi),
                                                      BlockSparseMatrix::Storage::kSymmetricUpper),
                         bo);
  r.propagated = Matrix::Identity(24, 24);
  EXPECT_EQ(kernel.Propagate(&r.propagated, 500).status, Status::kSuccess);

  Predictor predictor;
  PredictorOptions po;
  po.kernel.num_threads = 1;
  predictor.Prepare(Phi, Qd, po);
  JosephUpdater updater;
  const Matrix H = Matrix::Identity(3, 24);
  const Matrix R = Matrix::Identity(3, 3) * 0.01;
  r.filtered = Matrix::Identity(24, 24);
  for (int k = 1; k <= 200; ++k) {
    EXPECT_EQ(predictor.Predict(&r.filtered), Status::kSuccess);
    if (k % 10 == 0) EXPECT_EQ(updater.Update(&r.filtered, H, R).status, Status::kSuccess);
  }
  return r;
}

TEST(Concurrency, IndependentComputationsMatchTheirSerialRuns) {
  std::vector<Results> alone;
  for (int t = 0; t < kThreads; ++t) alone.push_back(Compute(100u + static_cast<unsigned>(t)));
  std::vector<Results> together(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&together, t] { together[t] = Compute(100u + static_cast<unsigned>(t)); });
  for (std::thread& th : threads) th.join();
  for (int t = 0; t < kThreads; ++t) {
    SCOPED_TRACE(t);
    EXPECT_EQ(together[t].lyap_c, alone[t].lyap_c);
    EXPECT_EQ(together[t].lyap_d, alone[t].lyap_d);
    EXPECT_EQ(together[t].phi, alone[t].phi);
    EXPECT_EQ(together[t].qd, alone[t].qd);
    EXPECT_EQ(together[t].propagated, alone[t].propagated);
    EXPECT_EQ(together[t].filtered, alone[t].filtered);
  }
  // The threads computed different problems: a shared buffer would not go unnoticed.
  EXPECT_NE(alone[0].lyap_c, alone[1].lyap_c);
}

TEST(Concurrency, OneSolverObjectPerThreadReusedForManyRightHandSides) {
  const Matrix F = test::RandomStableContinuous(25, 9);
  std::vector<Matrix> Qs;
  for (int k = 0; k < 2 * kThreads; ++k) Qs.push_back(test::RandomPsd(25, 3, 40u + static_cast<unsigned>(k)));
  std::vector<Matrix> alone(Qs.size()), together(Qs.size());
  LyapunovOptions lo;
  lo.method = LyapunovMethod::kBartelsStewart;  // serial inside: the threads are the concurrency
  lo.num_threads = 1;
  {
    LyapunovSolver solver(EquationKind::kContinuous, lo);
    solver.compute(F);
    for (size_t k = 0; k < Qs.size(); ++k) ASSERT_EQ(solver.solve(Qs[k], &alone[k]), Status::kSuccess);
  }
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      LyapunovSolver solver(EquationKind::kContinuous, lo);
      solver.compute(F);
      for (size_t k = static_cast<size_t>(t); k < Qs.size(); k += kThreads)
        EXPECT_EQ(solver.solve(Qs[k], &together[k]), Status::kSuccess);
    });
  for (std::thread& th : threads) th.join();
  for (size_t k = 0; k < Qs.size(); ++k) EXPECT_EQ(together[k], alone[k]) << k;
}

// A per-call token stops only the run that holds it: one long propagation is cancelled from
// the controlling thread while an independent one on another thread runs to completion.
TEST(Concurrency, CancellationTokenStopsOnlyItsOwnRun) {
  Matrix Phi, Qd;
  InsLike(5, &Phi, &Qd);
  const long long kLong = 100'000'000;  // far longer than the test: only the token ends it
  PropagationOptions cancellable;
  cancellable.num_threads = 1;
  cancellable.cancel = CancellationToken::Create();
  ASSERT_TRUE(cancellable.cancel.cancellable());
  PropagationOptions plain;
  plain.num_threads = 1;
  Matrix P_long = Matrix::Identity(24, 24), P_short = Matrix::Identity(24, 24);
  PropagationSummary long_run, short_run;
  std::thread a([&] { long_run = Propagate(Phi, Qd, &P_long, kLong, cancellable); });
  std::thread b([&] { short_run = Propagate(Phi, Qd, &P_short, 3000, plain); });
  b.join();  // the independent run finishes while the long one is still going
  cancellable.cancel.Cancel();
  a.join();
  EXPECT_EQ(short_run.status, Status::kSuccess) << short_run.message;
  EXPECT_EQ(short_run.steps, 3000);
  EXPECT_EQ(long_run.status, Status::kCancelled) << long_run.message;
  EXPECT_LT(long_run.steps, kLong);
  EXPECT_TRUE(P_long.allFinite());
  // A default token sees only the process-wide request, which nobody set.
  EXPECT_FALSE(CancellationToken().IsCancelled());
  CancellationToken().Cancel();  // no flag of its own: no effect
  EXPECT_FALSE(CancellationRequested());
}

}  // namespace
}  // namespace covprop
