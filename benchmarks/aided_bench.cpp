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

#include <benchmark/benchmark.h>

#include <cmath>
#include <string>
#include <vector>

#include "bench_support.hpp"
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
  for (int i = 0; i < 9; ++i) nav.push_back("e" + std::to_string(i));
  for (int i = 0; i < ns; ++i) sensors.push_back("s" + std::to_string(i));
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

}  // namespace
}  // namespace covprop::bench
