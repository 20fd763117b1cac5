#pragma once
// Kernels shared by the two engines of the overlapping Allan variance (allan_data.cpp: the
// phase array; allan_streaming.cpp: the phase rebuilt per window from the mapping), so that
// both compute every phase value and every chunk sum with the same arithmetic, bit for bit
// (docs/allan.md#data). Private to the analysis layer.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "covprop/analysis/allan_data.hpp"

namespace covprop::allan_detail {

// The phase of each axis, theta_0 = 0, theta_{p+1} = theta_p + scale (y_p - offset), built in
// blocks of kBlock samples: inside a block a plain double running sum from 0 (its rounding is
// bounded by the block, not by N), added to the block's base, itself summed in long double.
constexpr size_t kBlock = 4096;

// Inside a block four segments of kBlock / 4 rows, each summed from 0 by its own chain (four
// independent additions in flight instead of one), then joined: the same bits in both passes.
constexpr size_t kSegments = 4, kSegment = kBlock / kSegments;

// Terms per chunk of k: the second differences of a chunk are summed in double, the chunk sums
// exactly (AllanExactSum), so the result does not depend on how chunks are shared among threads.
constexpr size_t kChunk = 8192;

// Segment sums of one block of `rows` rows of one axis: *seg the totals, and with kStore
// w[r] = the sum of v over the rows of r's segment before r, v = scale (y - offset).
template <bool kStore, class T>
inline void SegmentSums(const T* y, size_t stride, size_t rows, double offset, double scale,
                        double* w, double* seg) {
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
inline double SegmentStarts(const double* seg, double* o) {
  o[0] = 0.0;
  for (size_t q = 0; q < kSegments; ++q) o[q + 1] = o[q] + seg[q];
  return o[kSegments];
}

// The block's total sum of v (the next block's base minus this one's).
template <class T>
inline double BlockTotal(const T* y, size_t stride, size_t rows, double offset, double scale) {
  double seg[kSegments], o[kSegments + 1];
  SegmentSums<false>(y, stride, rows, offset, scale, nullptr, seg);
  return SegmentStarts(seg, o);
}

// Phase values of one block: theta[r] = base + (o[q] + w[r]) for r in [0, rows); returns the
// block's total, as BlockTotal().
template <class T>
inline double BlockPhase(const T* y, size_t stride, size_t rows, double offset, double scale,
                         double base, double* theta) {
  double seg[kSegments], o[kSegments + 1];
  SegmentSums<true>(y, stride, rows, offset, scale, theta, seg);
  const double total = SegmentStarts(seg, o);
  for (size_t q = 0; q < kSegments; ++q) {  // segment by segment: o[q] fixed, vectorizable
    const double oq = o[q];
    for (size_t r = q * kSegment; r < std::min(rows, (q + 1) * kSegment); ++r)
      theta[r] = base + (oq + theta[r]);
  }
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

// Sum of d_k^2, d_k = w2[k] - 2 w1[k] + w0[k], k < len: eight fixed lanes (vectorizable
// without reassociation, the same bits on every machine), added pairwise at the end.
inline double SquaredSecondDifferences(const double* w0, const double* w1, const double* w2,
                                       size_t len) {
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

// The exact sum of non-negative doubles (a fixed-point integer spanning the whole double range,
// 64-bit limbs), so that adding chunk sums in any order or grouping gives the same result; one
// rounding at the end. Non-finite terms are kept aside and returned as such.
class AllanExactSum {
 public:
  void Add(double x) {
    if (!(x > 0.0)) {
      if (x != 0.0) special_ += x;  // NaN, or a negative value (never from a sum of squares)
      return;
    }
    if (!std::isfinite(x)) {
      special_ += x;
      return;
    }
    int e;
    const double f = std::frexp(x, &e);  // x = f 2^e, f in [0.5, 1)
    // x = mant 2^(e - 53) with mant < 2^53; bit position above 2^-1074.
    std::uint64_t mant = static_cast<std::uint64_t>(std::ldexp(f, 53));
    int p = e - 53 + 1074;
    if (p < 0) {  // subnormal: mant has trailing zeros to drop
      mant >>= -p;
      p = 0;
    }
    AddAt(mant, p);
  }
  void Add(const AllanExactSum& other) {
    std::uint64_t carry = 0;
    for (int j = 0; j < kLimbs; ++j) {
      const std::uint64_t a = limb_[j], b = other.limb_[j];
      const std::uint64_t s = a + b;
      const std::uint64_t c1 = s < a;
      const std::uint64_t t = s + carry;
      carry = c1 + (t < s);
      limb_[j] = t;
    }
    special_ += other.special_;
  }
  // The sum, rounded from the top 128 bits (deterministic: a function of the exact value).
  double Value() const {
    if (special_ != 0.0) return special_;
    int j = kLimbs - 1;
    while (j >= 0 && limb_[j] == 0) --j;
    if (j < 0) return 0.0;
    if (j == 0) return static_cast<double>(std::ldexp(static_cast<long double>(limb_[0]), -1074));
    long double v = static_cast<long double>(limb_[j]) * 0x1p64L + static_cast<long double>(limb_[j - 1]);
    if (j > 1) v += static_cast<long double>(limb_[j - 2]) * 0x1p-64L;
    return static_cast<double>(std::ldexp(v, 64 * (j - 1) - 1074));
  }

 private:
  static constexpr int kLimbs = 34;  // 2^(64 * 34) > 2^(1074 + 1024) with room for carries
  void AddAt(std::uint64_t mant, int p) {
    int j = p / 64;
    const int s = p % 64;
    const std::uint64_t lo = mant << s, hi = s == 0 ? 0 : mant >> (64 - s);
    std::uint64_t old = limb_[j];
    limb_[j] += lo;
    std::uint64_t carry = (limb_[j] < old) ? 1 : 0;
    ++j;
    old = limb_[j];
    limb_[j] += hi + carry;
    carry = limb_[j] < old ? 1 : 0;  // hi + carry is below 2^54, never 0 mod 2^64 unless 0
    for (++j; carry && j < kLimbs; ++j) carry = ++limb_[j] == 0;
  }
  std::uint64_t limb_[kLimbs] = {};
  double special_ = 0.0;
};

// Averaging factors: explicit taus rounded, or the octave (or denser) grid.
inline std::vector<long long> Factors(const AllanDataOptions& o, long long n) {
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

[[noreturn]] void ThrowNotFiniteSample(size_t row, const std::string& axis);

// The new engine (allan_streaming.cpp): per axis and factor the sum of squared second
// differences of the samples in place, with memory independent of the number of samples.
// *sums[a * m.size() + i]; throws InputError for a non-finite sample. Returns false when
// cancelled. Runs inside the caller's thread arena.
bool StreamingSecondDifferenceSums(const SampleView<float>& v, double scale,
                                   const std::vector<long long>& m,
                                   const std::vector<std::string>& names,
                                   const std::function<void(double)>& progress,
                                   std::vector<double>* sums);

}  // namespace covprop::allan_detail
