#include "covprop/analysis/allan_data.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <new>

#include <sys/mman.h>

#include <tbb/parallel_for.h>

#include "covprop/analysis/monte_carlo.hpp"
#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/internal/threads.hpp"
#include "allan_phase.hpp"

namespace covprop {

namespace allan_detail {

void ThrowNotFiniteSample(size_t row, const std::string& axis) {
  throw InputError("Allan data: sample " + std::to_string(row + 1) + " of axis " + axis +
                   " is not finite");
}

}  // namespace allan_detail

const char* ToString(AllanSampleKind kind) {
  return kind == AllanSampleKind::kRate ? "rate" : "increment";
}

bool FromString(const std::string& text, AllanSampleKind* kind) {
  if (text == "rate") *kind = AllanSampleKind::kRate;
  else if (text == "increment") *kind = AllanSampleKind::kIncrement;
  else return false;
  return true;
}

const char* ToString(AllanEngine engine) {
  return engine == AllanEngine::kPhaseArray ? "phase-array" : "streaming";
}

bool FromString(const std::string& text, AllanEngine* engine) {
  if (text == "phase-array") *engine = AllanEngine::kPhaseArray;
  else if (text == "streaming") *engine = AllanEngine::kStreaming;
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
      return m == 1 ? 2.0 * (N - 2.0) * (N - 2.0) / (2.3 * N - 4.9)
                    : 5.0 * N * N / (4.0 * M * (N + 3.0 * M));
    case -2:  // random walk of rate
      return (N - 2.0) / M * ((N - 1.0) * (N - 1.0) - 3.0 * M * (N - 1.0) + 4.0 * M * M) /
             ((N - 3.0) * (N - 3.0));
    default:
      throw InputError("AllanEdf: alpha must be one of 2, 1, 0, -1, -2");
  }
}

double AllanSlopeStandardError(long long n_phase, long long m_lo, long long m_hi) {
  if (!(m_lo >= 1 && m_hi > m_lo && n_phase >= 2 * m_hi + 1))
    throw InputError("AllanSlopeStandardError: need 1 <= m_lo < m_hi and N >= 2 m_hi + 1");
  // Var ln(chi^2_nu / nu) ~ 2 / nu, nu the white-rate EDF (floored at 1, as the intervals).
  const double v_lo = 2.0 / std::max(1.0, AllanEdf(0, n_phase, m_lo)),
               v_hi = 2.0 / std::max(1.0, AllanEdf(0, n_phase, m_hi));
  return std::sqrt(v_lo + v_hi) / std::log(static_cast<double>(m_hi) / static_cast<double>(m_lo));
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

// An uninitialized array of doubles in its own anonymous mapping, on transparent huge pages
// where the kernel offers them: first-touch faults of 4 KiB pages cost more than the whole
// computation on a virtual machine (about 1 s for 240 MB against 20 ms with 2 MiB pages).
class PhaseArray {
 public:
  explicit PhaseArray(size_t n) : bytes_(std::max<size_t>(8 * n, 1)) {
    void* p = ::mmap(nullptr, bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
    ::madvise(p, bytes_, MADV_HUGEPAGE);
#endif
    data_ = static_cast<double*>(p);
  }
  ~PhaseArray() { ::munmap(data_, bytes_); }
  PhaseArray(const PhaseArray&) = delete;
  PhaseArray& operator=(const PhaseArray&) = delete;
  double* get() const { return data_; }
  double& operator[](size_t i) const { return data_[i]; }

 private:
  size_t bytes_;
  double* data_ = nullptr;
};

// Phase arrays (N + 1 values per axis) of samples in place, in parallel over blocks: pass 1
// the block totals (and the finiteness check), their long double prefix sums the bases,
// pass 2 the phases. The bits do not depend on the number of threads.
template <class T>
std::vector<std::unique_ptr<PhaseArray>> PhaseInPlace(const allan_detail::SampleView<T>& v, double scale,
                                                    const std::vector<std::string>& names) {
  using namespace allan_detail;
  const size_t na = v.offset.size(), n = v.rows, blocks = (n + kBlock - 1) / kBlock;
  const std::vector<double> off = Offsets(v);
  std::vector<double> total(na * blocks);
  tbb::parallel_for(size_t{0}, blocks, [&](size_t b) {
    const size_t lo = b * kBlock, rows = std::min(kBlock, n - lo);
    for (size_t a = 0; a < na; ++a)
      total[a * blocks + b] =
          BlockTotal(v.data + lo * v.stride + v.offset[a], v.stride, rows, off[a], scale);
  });
  for (size_t a = 0; a < na; ++a)
    for (size_t b = 0; b < blocks; ++b)
      if (!std::isfinite(total[a * blocks + b]))
        for (size_t r = b * kBlock; r < n; ++r)
          if (!std::isfinite(static_cast<double>(v.data[r * v.stride + v.offset[a]])))
            ThrowNotFiniteSample(r, names[a]);
  std::vector<double> base(na * blocks);
  for (size_t a = 0; a < na; ++a) {
    long double s = 0.0L;
    for (size_t b = 0; b < blocks; ++b) {
      base[a * blocks + b] = static_cast<double>(s);
      s += total[a * blocks + b];
    }
  }
  std::vector<std::unique_ptr<PhaseArray>> theta(na);
  for (auto& t : theta) t = std::make_unique<PhaseArray>(n + 1);
  tbb::parallel_for(size_t{0}, blocks, [&](size_t b) {
    const size_t lo = b * kBlock, rows = std::min(kBlock, n - lo);
    for (size_t a = 0; a < na; ++a) {
      const double t = BlockPhase(v.data + lo * v.stride + v.offset[a], v.stride, rows, off[a],
                                  scale, base[a * blocks + b], theta[a]->get() + lo);
      if (b + 1 == blocks) (*theta[a])[n] = base[a * blocks + b] + t;
    }
  });
  return theta;
}

// Chunks per batch (between progress reports and cancellation checks).
constexpr size_t kBatch = 64;

// The phase-array engine: sums of squared second differences from the phase arrays theta[a]
// (n + 1 values each), in chunks of k: every axis and every tau of a chunk at once, so the phase
// around k streams through the cache once per chunk (for m below the chunk the three windows
// overlap). Chunk sums added exactly. False when cancelled.
bool PhaseArraySums(const std::vector<const double*>& theta, long long n,
                    const std::vector<long long>& ms, const std::function<void(double)>& progress,
                    int num_threads, std::vector<double>* out) {
  using namespace allan_detail;
  const size_t na = theta.size(), nt = ms.size(), np = static_cast<size_t>(n) + 1;
  std::vector<size_t> terms(nt);
  for (size_t i = 0; i < nt; ++i) terms[i] = np - 2 * static_cast<size_t>(ms[i]);
  const size_t chunks = (terms[0] + kChunk - 1) / kChunk;  // m[0] is the smallest
  std::vector<AllanExactSum> sums(na * nt);
  std::vector<double> partial(kBatch * na * nt);
  bool cancelled = false;
  internal::WithThreads(num_threads, [&] {
    for (size_t c0 = 0; c0 < chunks; c0 += kBatch) {
      if (CancellationRequested()) {
        cancelled = true;
        return;
      }
      const size_t c1 = std::min(chunks, c0 + kBatch);
      tbb::parallel_for(c0, c1, [&](size_t c) {
        double* part = partial.data() + (c - c0) * na * nt;
        const size_t k0 = c * kChunk;
        for (size_t a = 0; a < na; ++a) {
          const double* th = theta[a];
          for (size_t i = 0; i < nt; ++i) {
            const size_t m = static_cast<size_t>(ms[i]);
            const size_t len = k0 < terms[i] ? std::min(kChunk, terms[i] - k0) : 0;
            part[a * nt + i] = SquaredSecondDifferences(th + k0, th + k0 + m, th + k0 + 2 * m, len);
          }
        }
      });
      for (size_t c = c0; c < c1; ++c)
        for (size_t j = 0; j < na * nt; ++j) sums[j].Add(partial[(c - c0) * na * nt + j]);
      if (progress) progress(0.1 + 0.9 * static_cast<double>(c1) / chunks);
    }
  });
  if (cancelled) return false;
  out->resize(na * nt);
  for (size_t j = 0; j < na * nt; ++j) (*out)[j] = sums[j].Value();
  return true;
}

}  // namespace

AllanDataSummary OverlappingAllanVariance(AllanDataSource& source, const AllanDataOptions& o) {
  using namespace allan_detail;
  const auto start = std::chrono::steady_clock::now();
  std::string why;
  if (!o.IsValid(&why)) throw InputError("AllanDataOptions: " + why);
  const int na = source.num_axes();
  if (na < 1 || na > 6) throw InputError("Allan data: 1 to 6 axes");
  AllanDataSummary out;
  out.axis_names = source.axis_names();
  out.sample_period = 1.0 / o.rate;
  const double scale = o.kind == AllanSampleKind::kRate ? out.sample_period : 1.0;

  std::vector<std::unique_ptr<PhaseArray>> owned;  // phase of a mapped source
  std::vector<std::vector<double>> acc(static_cast<size_t>(na));  // phase of a stream
  std::vector<const double*> theta(static_cast<size_t>(na), nullptr);
  std::vector<double> sums;  // [a * nt + i], the sums of squared second differences
  long long n = 0;
  AllanMappedSamples mapped;
  if (source.Mapped(&mapped)) {
    if (mapped.offset.size() != static_cast<size_t>(na))
      throw InputError("Allan data: the mapped source has the wrong number of axes");
    SampleView<float> v{mapped.data, mapped.rows, mapped.stride, mapped.offset};
    n = static_cast<long long>(v.rows);
    if (n >= 4 && o.engine == AllanEngine::kStreaming) {
      out.m = Factors(o, n);
      if (out.m.empty()) throw InputError("Allan data: no averaging time fits the record");
      bool done = false;
      internal::WithThreads(o.num_threads, [&] {
        done = StreamingSecondDifferenceSums(v, scale, out.m, out.axis_names, o.progress, &sums);
      });
      out.samples = n;
      if (!done) {
        out.status = Status::kCancelled;
        out.message = "cancelled (interrupt)";
        return out;
      }
    } else if (n >= 4) {
      internal::WithThreads(o.num_threads, [&] { owned = PhaseInPlace(v, scale, out.axis_names); });
    }
    for (size_t a = 0; a < owned.size(); ++a) theta[a] = owned[a]->get();
    if (o.progress && sums.empty()) o.progress(0.1);
  } else {
    // A stream: blocks as they come, the same block phase on a running long double base.
    const long long hint = source.size_hint();
    for (auto& t : acc)
      if (hint > 0) t.reserve(static_cast<size_t>(hint) + 1);
    std::vector<double> block(kBlock * static_cast<size_t>(na)), offset(na, 0.0);
    std::vector<long double> base(na, 0.0L);
    for (bool first = true;; first = false) {
      const size_t rows = source.Read(block.data(), kBlock);
      if (rows == 0) break;
      if (first) {
        SampleView<double> v{block.data(), rows, static_cast<size_t>(na), {}};
        for (int a = 0; a < na; ++a) v.offset.push_back(static_cast<size_t>(a));
        offset = Offsets(v);
      }
      for (int a = 0; a < na; ++a) {
        for (size_t r = 0; r < rows; ++r)
          if (!std::isfinite(block[r * na + a])) ThrowNotFiniteSample(n + r, out.axis_names[a]);
        std::vector<double>& t = acc[a];
        t.resize(static_cast<size_t>(n) + rows);
        base[a] += BlockPhase(block.data() + a, static_cast<size_t>(na), rows, offset[a], scale,
                              static_cast<double>(base[a]), t.data() + n);
      }
      n += static_cast<long long>(rows);
      if (o.progress && hint > 0) o.progress(0.5 * std::min(1.0, static_cast<double>(n) / hint));
      if (CancellationRequested()) break;
    }
    for (int a = 0; a < na; ++a) {
      acc[a].push_back(static_cast<double>(base[a]));
      theta[a] = acc[a].data();
    }
  }
  out.samples = n;
  if (sums.empty()) {
    if (CancellationRequested()) {
      out.status = Status::kCancelled;
      out.message = "cancelled (interrupt) while reading";
      return out;
    }
    if (n < 4)
      throw InputError("Allan data: at least 4 samples are needed, got " + std::to_string(n));
    out.m = Factors(o, n);
    if (out.m.empty()) throw InputError("Allan data: no averaging time fits the record");
    if (!PhaseArraySums(theta, n, out.m, o.progress, o.num_threads, &sums)) {
      out.status = Status::kCancelled;
      out.message = "cancelled (interrupt)";
      return out;
    }
  }
  const size_t nt = out.m.size();
  for (long long m : out.m) out.tau.push_back(static_cast<double>(m) * out.sample_period);
  out.avar.assign(na, std::vector<double>(nt));
  const size_t np = static_cast<size_t>(n) + 1;
  for (int a = 0; a < na; ++a)
    for (size_t i = 0; i < nt; ++i)
      out.avar[a][i] = sums[a * nt + i] / (2.0 * out.tau[i] * out.tau[i] *
                                           static_cast<double>(np - 2 * static_cast<size_t>(out.m[i])));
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
      int alpha = AllanAlphaFromSlope(mu);
      // White phase noise keeps about N/2 degrees of freedom at every m; read it only where the
      // slope is resolved, else a chance dip among few terms pins the curve there
      // (docs/allan.md#confidence-intervals): then the previous tau's type.
      if (alpha == 2 && !(hi > lo && AllanSlopeStandardError(n + 1, out.m[lo], out.m[hi]) <=
                                         kResolvedSlope))
        alpha = i > 0 ? out.alpha[a][i - 1] : 0;
      const double edf = std::max(1.0, AllanEdf(alpha, n + 1, out.m[i]));
      out.alpha[a][i] = alpha;
      out.edf[a][i] = edf;
      AllanInterval(out.avar[a][i], edf, o.confidence, &out.lower[a][i], &out.upper[a][i]);
    }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace covprop
