/// \file
/// Cost of the aided analysis's measurement updates against n (docs/analysis.md#cost).
///
/// Model at n = 9 + 60 k states (k IMUs: 69, 609, 2409), `time: discrete` with Phi as in
/// propagation_bench.cpp (9 dense navigation rows, a diagonal sensor tail) and one noise on
/// the first navigation state (so the set-up costs n^2, not n^3), P0 = I + a dense low-rank part.
/// A position fix (3 scalar rows on states 0, 1, 2, sigma 3 m) at every step. Each iteration runs
/// AnalyzeCovariance for S steps with and without the updates; the counters are
///   per_update_us   (aided loop - unaided loop) / (3 S), microseconds per scalar update
///   per_update_ns_per_n2   the same divided by n^2 (constant when the update is Theta(n^2))
///   predict_us      the unaided loop per step
/// The manual time is the aided loop. The dense Joseph update changes every entry of P once h
/// touches a correlated state, so a scalar update is Theta(n^2) (n^2 / 2 entries of the upper
/// triangle), whatever nnz(h); only the gain P h^T is n nnz(h).
///
/// `aided_update_parts/n:N` times the two parts of one scalar update apart, on a dense SPD P
/// (n = 69, 609, 2409) and a row h on 3 columns, through the library kernel's two parts
/// (ScalarJosephUpdater::ComputeGain and ApplyRankOne, analysis/src/covariance_analysis_update.hpp):
///   gain_ns, gain_ns_per_n              u = P h^T, s = h u + r, k = u / s: n nnz(h), linear in n
///   rank_one_ns, rank_one_ns_per_n2     P <- P - k u^T - u k^T + s k k^T on the upper triangle,
///                                       mirrored: n^2 / 2 entries, Theta(n^2)

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "covariance_analysis_update.hpp"  // analysis/src: the update kernel's two parts
#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/models/model_file.hpp"

namespace covprop::bench {
namespace {

LoadedModel AidedModel(int n, long long steps) {
  LoadedModel m;
  m.name = "aided_bench";
  m.discrete = true;
  m.default_dt = 1.0;
  m.default_duration = static_cast<double>(steps);
  const int ns = n - 9;
  const Matrix R = RandomScaled(n, 4242 + static_cast<unsigned>(n));
  LinearModel& L = m.model;
  L.F = Matrix::Zero(n, n);
  L.F.topRows(9) = R.topRows(9) * 0.05;
  L.F.topLeftCorner(9, 9) += Matrix::Identity(9, 9);
  for (int i = 9; i < n; ++i) L.F(i, i) = (i % 2) ? 1.0 : std::exp(-0.01 / 300.0);
  L.G = Matrix::Zero(n, 1);
  L.G(0, 0) = 1.0;
  L.Qc = Matrix::Constant(1, 1, 1e-4);
  std::vector<std::string> nav, sensors;
  // std::string(1, c) + ...: GCC 12 warns (-Wrestrict, a false positive) on "e" + to_string.
  for (int i = 0; i < 9; ++i) nav.push_back(std::string(1, 'e') + std::to_string(i));
  for (int i = 0; i < ns; ++i) sensors.push_back(std::string(1, 's') + std::to_string(i));
  L.states.AddBlock("nav", nav);
  L.states.AddBlock("imu", sensors);
  L.noise_names = {"w"};
  const Matrix low = R.leftCols(5);
  m.P0 = Matrix::Identity(n, n) + low * low.transpose();
  m.P0 = 0.5 * (m.P0 + m.P0.transpose());
  m.state_units.assign(static_cast<size_t>(n), "");
  MeasurementSpec fix;
  fix.name = "fix";
  fix.kind = "states";
  for (Eigen::Index j = 0; j < 3; ++j) fix.rows.push_back({{j}, {1.0}});
  fix.R = 9.0 * Matrix::Identity(3, 3);
  fix.schedule.period = 1.0;
  fix.schedule.start = 1.0;
  m.measurements.push_back(fix);
  return m;
}

void RunAidedUpdates(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const long long steps = state.range(1);
  const LoadedModel m = AidedModel(n, steps);
  CovarianceAnalysisOptions o;
  o.record_interval = static_cast<double>(steps);
  double aided = 0, unaided = 0;
  for (auto _ : state) {
    o.apply_updates = true;
    const CovarianceAnalysisSummary a = AnalyzeCovariance(m, o);
    o.apply_updates = false;
    const CovarianceAnalysisSummary u = AnalyzeCovariance(m, o);
    if (a.status != Status::kSuccess || u.status != Status::kSuccess)
      Fail("aided_bench: " + a.message + u.message);
    if (a.updates[0].updates != steps) Fail("aided_bench: wrong update count");
    aided = a.seconds;
    unaided = u.seconds;
    state.SetIterationTime(aided);
  }
  const double scalars = 3.0 * static_cast<double>(steps);
  const double per_update = (aided - unaided) / scalars;
  state.counters["per_update_us"] = per_update * 1e6;
  state.counters["per_update_ns_per_n2"] = per_update * 1e9 / (double(n) * n);
  state.counters["predict_us"] = unaided / static_cast<double>(steps) * 1e6;
}

BENCHMARK(RunAidedUpdates)
    ->Name("aided_updates")
    ->ArgNames({"n", "steps"})
    ->Args({69, 2000})
    ->Args({609, 100})
    ->Args({2409, 8})
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

// The parts of one scalar Joseph update (see the file comment): 8 updates per iteration, each
// timed in two parts, from a fresh copy of P0 (not timed); an optimal-gain update keeps P SPD.
void RunAidedUpdateParts(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const Matrix A = RandomScaled(static_cast<int>(n), 777 + static_cast<unsigned>(n));
  const Matrix P0 = A * A.transpose() / static_cast<double>(n) + Matrix::Identity(n, n);
  const covprop::MeasurementRow h{{0, 1, 2}, {1.0, 1.0, 1.0}};
  const double r = 9.0;
  covprop::analysis_internal::ScalarJosephUpdater updater;
  Matrix P = P0;
  double gain_s = 0, rank_one_s = 0;
  long long updates = 0;
  for (auto _ : state) {
    P = P0;
    const double before = gain_s + rank_one_s;
    for (int rep = 0; rep < 8; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      if (!updater.ComputeGain(P, h, r)) state.SkipWithError("innovation variance not positive");
      const auto t1 = std::chrono::steady_clock::now();
      updater.ApplyRankOne(&P);
      const auto t2 = std::chrono::steady_clock::now();
      gain_s += std::chrono::duration<double>(t1 - t0).count();
      rank_one_s += std::chrono::duration<double>(t2 - t1).count();
      ++updates;
    }
    benchmark::DoNotOptimize(P.data());
    state.SetIterationTime(gain_s + rank_one_s - before);  // this iteration's 8 updates
  }
  const double nd = static_cast<double>(n), per = 1e9 / static_cast<double>(updates);
  state.counters["gain_ns"] = gain_s * per;
  state.counters["gain_ns_per_n"] = gain_s * per / nd;
  state.counters["rank_one_ns"] = rank_one_s * per;
  state.counters["rank_one_ns_per_n2"] = rank_one_s * per / (nd * nd);
}

BENCHMARK(RunAidedUpdateParts)
    ->Name("aided_update_parts")
    ->ArgNames({"n"})
    ->Arg(69)
    ->Arg(609)
    ->Arg(2409)
    ->Iterations(20)
    ->UseManualTime()
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace covprop::bench
