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
      return m == 1 ? 2.0 * (N - 2.0) * (N - 2.0) / (2.3 * N - 4.9)
                    : 5.0 * N * N / (4.0 * M * (N + 3.0 * M));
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

// The phase of each axis, theta_0 = 0, theta_{p+1} = theta_p + scale (y_p - offset), built in
// blocks of kBlock samples: inside a block a plain double running sum from 0 (its rounding is
// bounded by the block, not by N), added to the block's base, itself summed in long double.
constexpr size_t kBlock = 4096;

// Inside a block four segments of kBlock / 4 rows, each summed from 0 by its own chain (four
// independent additions in flight instead of one), then joined: the same bits in both passes.
constexpr size_t kSegments = 4, kSegment = kBlock / kSegments;

// Segment sums of one block of `rows` rows of one axis: *seg the totals, and with kStore
// w[r] = the sum of v over the rows of r's segment before r, v = scale (y - offset).
template <bool kStore, class T>
void SegmentSums(const T* y, size_t stride, size_t rows, double offset, double scale, double* w,
                 double* seg) {
  double u[kSegments] = {0.0, 0.0, 0.0, 0.0};
  if (rows == kBlock) {
    for (size_t i = 0; i < kSegment; ++i)
      for (size_t q = 0; q < kSegments; ++q) {
        const size_t r = q * kSegment + i;
        if constexpr (kStore) w[r] = u[q];
        u[q] += scale * (static_cast<double>(y[r * stride]) - offset);
      }
  } else {
    for (size_t q = 0; q < kSegments; ++q)
      for (size_t r = q * kSegment; r < std::min(rows, (q + 1) * kSegment); ++r) {
        if constexpr (kStore) w[r] = u[q];
        u[q] += scale * (static_cast<double>(y[r * stride]) - offset);
      }
  }
  for (size_t q = 0; q < kSegments; ++q) seg[q] = u[q];
}

// Where each segment starts within the block (o[q]); returns the block's total.
double SegmentStarts(const double* seg, double* o) {
  o[0] = 0.0;
  for (size_t q = 0; q < kSegments; ++q) o[q + 1] = o[q] + seg[q];
  return o[kSegments];
}

// The block's total sum of v (the next block's base minus this one's).
template <class T>
double BlockTotal(const T* y, size_t stride, size_t rows, double offset, double scale) {
  double seg[kSegments], o[kSegments + 1];
  SegmentSums<false>(y, stride, rows, offset, scale, nullptr, seg);
  return SegmentStarts(seg, o);
}

// Phase values of one block: theta[r] = base + (o[q] + w[r]) for r in [0, rows); returns the
// block's total, as BlockTotal().
template <class T>
double BlockPhase(const T* y, size_t stride, size_t rows, double offset, double scale, double base,
                  double* theta) {
  double seg[kSegments], o[kSegments + 1];
  SegmentSums<true>(y, stride, rows, offset, scale, theta, seg);
  const double total = SegmentStarts(seg, o);
  for (size_t r = 0; r < rows; ++r) theta[r] = base + (o[r / kSegment] + theta[r]);
  return total;
}

// Samples in place: axis a of row r is data[r * stride + offset[a]].
template <class T>
struct SampleView {
  const T* data = nullptr;
  size_t rows = 0, stride = 0;
  std::vector<size_t> offset;
};

// Mean of the first samples, removed from each axis (it changes no second difference, but
// keeps the phase small); 0 where those samples are not all finite (reported later).
template <class T>
std::vector<double> Offsets(const SampleView<T>& v) {
  const size_t k = std::min<size_t>(v.rows, 4096);
  std::vector<double> off(v.offset.size(), 0.0);
  for (size_t a = 0; a < off.size(); ++a) {
    double s = 0.0;
    for (size_t r = 0; r < k; ++r) s += static_cast<double>(v.data[r * v.stride + v.offset[a]]);
    off[a] = std::isfinite(s) && k > 0 ? s / static_cast<double>(k) : 0.0;
  }
  return off;
}

[[noreturn]] void ThrowNotFinite(size_t row, const std::string& axis) {
  throw InputError("Allan data: sample " + std::to_string(row + 1) + " of axis " + axis +
                   " is not finite");
}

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
std::vector<std::unique_ptr<PhaseArray>> PhaseInPlace(const SampleView<T>& v, double scale,
                                                    const std::vector<std::string>& names) {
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
            ThrowNotFinite(r, names[a]);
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

// Sum of d_k^2, d_k = w2[k] - 2 w1[k] + w0[k], k < len: eight fixed lanes (vectorizable
// without reassociation, the same bits on every machine), added pairwise at the end.
double SquaredSecondDifferences(const double* w0, const double* w1, const double* w2, size_t len) {
  double acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  size_t k = 0;
  for (; k + 8 <= len; k += 8)
    for (size_t l = 0; l < 8; ++l) {
      const double d = w2[k + l] - 2.0 * w1[k + l] + w0[k + l];
      acc[l] += d * d;
    }
  for (size_t l = 0; k < len; ++k, ++l) {
    const double d = w2[k] - 2.0 * w1[k] + w0[k];
    acc[l] += d * d;
  }
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

// Terms per chunk of k, and chunks per batch (between progress reports and cancellation
// checks): fixed, so the partial sums and their order are the same for any thread count.
constexpr size_t kChunk = 8192;
constexpr size_t kBatch = 64;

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

  std::vector<std::unique_ptr<PhaseArray>> owned;  // phase of a mapped source
  std::vector<std::vector<double>> acc(static_cast<size_t>(na));  // phase of a stream
  std::vector<const double*> theta(static_cast<size_t>(na), nullptr);
  long long n = 0;
  AllanMappedSamples mapped;
  if (source.Mapped(&mapped)) {
    if (mapped.offset.size() != static_cast<size_t>(na))
      throw InputError("Allan data: the mapped source has the wrong number of axes");
    SampleView<float> v{mapped.data, mapped.rows, mapped.stride, mapped.offset};
    n = static_cast<long long>(v.rows);
    if (n >= 4)
      internal::WithThreads(o.num_threads, [&] { owned = PhaseInPlace(v, scale, out.axis_names); });
    for (size_t a = 0; a < owned.size(); ++a) theta[a] = owned[a]->get();
    if (o.progress) o.progress(0.1);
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
          if (!std::isfinite(block[r * na + a])) ThrowNotFinite(n + r, out.axis_names[a]);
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
  // Chunks of k: every axis and every tau of a chunk at once, so the phase around k streams
  // through the cache once per chunk (for m below the chunk the three windows overlap).
  const size_t np = static_cast<size_t>(n) + 1;
  std::vector<size_t> terms(nt);
  for (size_t i = 0; i < nt; ++i) terms[i] = np - 2 * static_cast<size_t>(out.m[i]);
  const size_t chunks = (terms[0] + kChunk - 1) / kChunk;  // m[0] is the smallest
  std::vector<long double> sums(na * nt, 0.0L);
  std::vector<double> partial(kBatch * na * nt);
  bool cancelled = false;
  internal::WithThreads(o.num_threads, [&] {
    for (size_t c0 = 0; c0 < chunks; c0 += kBatch) {
      if (CancellationRequested()) {
        cancelled = true;
        return;
      }
      const size_t c1 = std::min(chunks, c0 + kBatch);
      tbb::parallel_for(c0, c1, [&](size_t c) {
        double* part = partial.data() + (c - c0) * na * nt;
        const size_t k0 = c * kChunk;
        for (int a = 0; a < na; ++a) {
          const double* th = theta[a];
          for (size_t i = 0; i < nt; ++i) {
            const size_t m = static_cast<size_t>(out.m[i]);
            const size_t len = k0 < terms[i] ? std::min(kChunk, terms[i] - k0) : 0;
            part[a * nt + i] = SquaredSecondDifferences(th + k0, th + k0 + m, th + k0 + 2 * m, len);
          }
        }
      });
      for (size_t c = c0; c < c1; ++c)
        for (size_t j = 0; j < na * nt; ++j) sums[j] += partial[(c - c0) * na * nt + j];
      if (o.progress) o.progress(0.1 + 0.9 * static_cast<double>(c1) / chunks);
    }
  });
  if (cancelled) {
    out.status = Status::kCancelled;
    out.message = "cancelled (interrupt)";
    return out;
  }
  for (int a = 0; a < na; ++a)
    for (size_t i = 0; i < nt; ++i)
      out.avar[a][i] = static_cast<double>(sums[a * nt + i]) /
                       (2.0 * out.tau[i] * out.tau[i] * static_cast<double>(terms[i]));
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
