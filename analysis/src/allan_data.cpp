#include "covprop/analysis/allan_data.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include <tbb/parallel_for.h>

#include "covprop/analysis/monte_carlo.hpp"
#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/internal/threads.hpp"

namespace covprop {

const char* ToString(AllanSampleKind kind) {
  return kind == AllanSampleKind::kRate ? "rate" : "increment";
}

bool FromString(const std::string& text, AllanSampleKind* kind) {
  if (text == "rate") *kind = AllanSampleKind::kRate;
  else if (text == "increment") *kind = AllanSampleKind::kIncrement;
  else return false;
  return true;
}

bool AllanDataOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(std::isfinite(rate) && rate > 0.0)) return fail("rate must be a finite number > 0");
  for (double t : tau)
    if (!(std::isfinite(t) && t > 0.0)) return fail("every tau must be finite and > 0");
  if (points_per_octave < 1 || points_per_octave > 64)
    return fail("points_per_octave must be in [1, 64]");
  if (!(max_fraction > 0.0 && max_fraction <= 0.5)) return fail("max_fraction must be in (0, 0.5]");
  if (!(confidence > 0.0 && confidence < 1.0)) return fail("confidence must be in (0, 1)");
  return internal::ValidThreadCount(num_threads, error);
}

double AllanEdf(int alpha, long long n_phase, long long m) {
  if (m < 1 || n_phase < 2 * m + 1) throw InputError("AllanEdf: need m >= 1 and N >= 2 m + 1");
  const double N = static_cast<double>(n_phase), M = static_cast<double>(m);
  switch (alpha) {
    case 2:  // white phase
      return (N + 1.0) * (N - 2.0 * M) / (2.0 * (N - M));
    case 1:  // flicker phase
      return std::exp(std::sqrt(std::log((N - 1.0) / (2.0 * M)) *
                                std::log((2.0 * M + 1.0) * (N - 1.0) / 4.0)));
    case 0:  // white rate (frequency)
      return (3.0 * (N - 1.0) / (2.0 * M) - 2.0 * (N - 2.0) / N) * 4.0 * M * M /
             (4.0 * M * M + 5.0);
    case -1:  // flicker rate
      return m == 1 ? 2.0 * (N - 2.0) / (2.3 * N - 4.9) : 5.0 * N * N / (4.0 * M * (N + 3.0 * M));
    case -2:  // random walk of rate
      return (N - 2.0) / M * ((N - 1.0) * (N - 1.0) - 3.0 * M * (N - 1.0) + 4.0 * M * M) /
             ((N - 3.0) * (N - 3.0));
    default:
      throw InputError("AllanEdf: alpha must be one of 2, 1, 0, -1, -2");
  }
}

int AllanAlphaFromSlope(double mu) {
  if (!std::isfinite(mu)) return 0;
  if (mu < -1.5) return 2;
  if (mu < -0.5) return 0;
  if (mu < 0.5) return -1;
  return -2;
}

void AllanInterval(double avar, double edf, double confidence, double* lower, double* upper) {
  const double d = std::max(edf, 1.0);
  *lower = avar * d / ChiSquareQuantile(0.5 * (1.0 + confidence), d);
  *upper = avar * d / ChiSquareQuantile(0.5 * (1.0 - confidence), d);
}

namespace {

// Averaging factors: explicit taus rounded, or the octave (or denser) grid.
std::vector<long long> Factors(const AllanDataOptions& o, long long n) {
  std::vector<long long> m;
  const long long m_hi = n / 2;
  if (!o.tau.empty()) {
    for (double t : o.tau) {
      const double v = std::round(t * o.rate);
      if (v >= 1.0 && v <= static_cast<double>(m_hi)) m.push_back(static_cast<long long>(v));
    }
  } else {
    const long long top = std::max<long long>(1, static_cast<long long>(o.max_fraction * n));
    for (int j = 0;; ++j) {
      const double v = std::round(std::pow(2.0, static_cast<double>(j) / o.points_per_octave));
      if (v > static_cast<double>(top)) break;
      m.push_back(static_cast<long long>(v));
    }
  }
  std::sort(m.begin(), m.end());
  m.erase(std::unique(m.begin(), m.end()), m.end());
  return m;
}

// Sum of squared second differences at factor m, in fixed chunks (the same bits whatever the
// number of threads).
double SecondDifferenceSum(const std::vector<double>& th, long long m) {
  const long long terms = static_cast<long long>(th.size()) - 2 * m;
  constexpr long long kChunk = 1 << 16;
  const long long chunks = (terms + kChunk - 1) / kChunk;
  std::vector<double> partial(static_cast<size_t>(chunks), 0.0);
  tbb::parallel_for(0LL, chunks, [&](long long c) {
    const long long lo = c * kChunk, hi = std::min(terms, lo + kChunk);
    const double* x = th.data();
    double s = 0.0;
    for (long long k = lo; k < hi; ++k) {
      const double d = x[k + 2 * m] - 2.0 * x[k + m] + x[k];
      s += d * d;
    }
    partial[static_cast<size_t>(c)] = s;
  });
  double total = 0.0;
  for (double p : partial) total += p;
  return total;
}

}  // namespace

AllanDataSummary OverlappingAllanVariance(AllanDataSource& source, const AllanDataOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  std::string why;
  if (!o.IsValid(&why)) throw InputError("AllanDataOptions: " + why);
  const int na = source.num_axes();
  if (na < 1 || na > 6) throw InputError("Allan data: 1 to 6 axes");
  AllanDataSummary out;
  out.axis_names = source.axis_names();
  out.sample_period = 1.0 / o.rate;
  const double scale = o.kind == AllanSampleKind::kRate ? out.sample_period : 1.0;

  // One pass: the phase of every axis (the first samples' mean removed, which changes no
  // second difference but keeps the phase small), compensated summation.
  const long long hint = source.size_hint();
  std::vector<std::vector<double>> theta(static_cast<size_t>(na));
  for (auto& t : theta) {
    if (hint > 0) t.reserve(static_cast<size_t>(hint) + 1);
    t.push_back(0.0);
  }
  std::vector<double> offset(static_cast<size_t>(na), 0.0), sum(static_cast<size_t>(na), 0.0),
      comp(static_cast<size_t>(na), 0.0);
  constexpr size_t kBlock = 1 << 16;
  std::vector<double> block(kBlock * static_cast<size_t>(na));
  long long n = 0;
  bool first = true;
  for (;;) {
    const size_t rows = source.Read(block.data(), kBlock);
    if (rows == 0) break;
    if (first) {
      const size_t k = std::min<size_t>(rows, 4096);
      for (int a = 0; a < na; ++a) {
        double s = 0.0;
        for (size_t r = 0; r < k; ++r) s += block[r * na + a];
        offset[a] = std::isfinite(s) ? s / k : 0.0;
      }
      first = false;
    }
    for (size_t r = 0; r < rows; ++r)
      for (int a = 0; a < na; ++a) {
        const double y = block[r * na + a];
        if (!std::isfinite(y))
          throw InputError("Allan data: sample " + std::to_string(n + r + 1) + " of axis " +
                           out.axis_names[a] + " is not finite");
        // Kahan summation of scale (y - offset).
        const double v = scale * (y - offset[a]) - comp[a];
        const double t = sum[a] + v;
        comp[a] = (t - sum[a]) - v;
        sum[a] = t;
        theta[a].push_back(t);
      }
    n += static_cast<long long>(rows);
    if (o.progress && hint > 0) o.progress(0.5 * std::min(1.0, static_cast<double>(n) / hint));
    if (CancellationRequested()) break;
  }
  out.samples = n;
  if (CancellationRequested()) {
    out.status = Status::kCancelled;
    out.message = "cancelled (interrupt) while reading";
    return out;
  }
  if (n < 4) throw InputError("Allan data: at least 4 samples are needed, got " + std::to_string(n));
  out.m = Factors(o, n);
  if (out.m.empty()) throw InputError("Allan data: no averaging time fits the record");
  const size_t nt = out.m.size();
  for (long long m : out.m) out.tau.push_back(static_cast<double>(m) * out.sample_period);
  out.avar.assign(na, std::vector<double>(nt));
  std::atomic<long long> done{0};
  const long long work = static_cast<long long>(na * nt);
  bool cancelled = false;
  internal::WithThreads(o.num_threads, [&] {
    for (int a = 0; a < na && !cancelled; ++a)
      for (size_t i = 0; i < nt; ++i) {
        if (CancellationRequested()) {
          cancelled = true;
          break;
        }
        const long long m = out.m[i];
        const double terms = static_cast<double>(static_cast<long long>(theta[a].size()) - 2 * m);
        out.avar[a][i] = SecondDifferenceSum(theta[a], m) / (2.0 * out.tau[i] * out.tau[i] * terms);
        if (o.progress) o.progress(0.5 + 0.5 * static_cast<double>(++done) / work);
      }
  });
  if (cancelled) {
    out.status = Status::kCancelled;
    out.message = "cancelled (interrupt)";
    return out;
  }
  // Confidence intervals from the local slope.
  out.lower.assign(na, std::vector<double>(nt));
  out.upper = out.lower;
  out.edf = out.lower;
  out.alpha.assign(na, std::vector<int>(nt));
  for (int a = 0; a < na; ++a)
    for (size_t i = 0; i < nt; ++i) {
      const size_t lo = i > 0 ? i - 1 : 0, hi = i + 1 < nt ? i + 1 : i;
      double mu = std::numeric_limits<double>::quiet_NaN();
      if (hi > lo && out.avar[a][lo] > 0.0 && out.avar[a][hi] > 0.0)
        mu = std::log(out.avar[a][hi] / out.avar[a][lo]) / std::log(out.tau[hi] / out.tau[lo]);
      const int alpha = AllanAlphaFromSlope(mu);
      const double edf = std::max(1.0, AllanEdf(alpha, n + 1, out.m[i]));
      out.alpha[a][i] = alpha;
      out.edf[a][i] = edf;
      AllanInterval(out.avar[a][i], edf, o.confidence, &out.lower[a][i], &out.upper[a][i]);
    }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace covprop
