#include "covprop/solvers/internal/diagonal_tail_kernel.hpp"

#include <algorithm>
#include <bit>

// One kernel body, compiled three times with different target attributes (GCC/Clang vector
// extensions, so no intrinsics and no per-ISA code): AVX-512 (8 lanes), AVX2+FMA (4 lanes) and
// the x86-64 baseline SSE2 (2 lanes). The variant is chosen once from the CPU. All variants sum
// over r in the same order, so a row's result does not depend on how rows are split into tasks.

namespace covprop::internal {
namespace {

constexpr std::uint64_t kExponent = 0x7ff0000000000000ULL;
constexpr std::uint64_t kExponentUnit = 0x0010000000000000ULL;  // carries into the sign bit
constexpr std::uint64_t kSign = 0x8000000000000000ULL;          // iff the exponent is all ones

// AddressSanitizer's use-after-return mode moves locals to a "fake stack" aligned to 32 bytes,
// while the compiler spills the accumulator array with 64-byte aligned AVX-512 stores: a fault
// in sanitizer builds only. The vector kernel (plain loads and stores of its arguments' arrays,
// checked by the callers' tests) is therefore not instrumented.
#define COVPROP_NO_FAKE_STACK __attribute__((no_sanitize_address))

// Vector path: rows [i0, i0 + LANES), head rows [g0, g0 + KB); with kFused also the elementwise
// part next(i, r) = (d_i d_r) P(i, r). Returns the sign bit set when a written value is not finite.
#define COVPROP_TAIL_KERNEL(NAME, ATTR, LANES, KBMAX)                                            \
  template <int KB, bool kFused>                                                                 \
  ATTR COVPROP_NO_FAKE_STACK std::uint64_t NAME##Vector(const TailKernelArgs& a, Eigen::Index i0, Eigen::Index g0,     \
                                  Eigen::Index r0, Eigen::Index r1) {                            \
    typedef double V __attribute__((vector_size((LANES) * 8), aligned(8), may_alias));           \
    typedef std::uint64_t U __attribute__((vector_size((LANES) * 8), aligned(8), may_alias));    \
    const Eigen::Index n = a.n, h = a.h;                                                         \
    V acc[KB > 0 ? KB : 1];                                                                      \
    for (int k = 0; k < KB; ++k)                                                                 \
      acc[k] = r0 == 0 ? V{} : *reinterpret_cast<const V*>(a.tt + (g0 + k) * n + i0);            \
    const V di = *reinterpret_cast<const V*>(a.d + i0);                                          \
    U bad = U{};                                                                                 \
    for (Eigen::Index r = r0; r < r1; ++r) {                                                     \
      const V p = *reinterpret_cast<const V*>(a.P + r * n + i0);                                 \
      /* The next vector's piece of this column: the sweeps go across pages (stride n), which */ \
      /* the hardware prefetchers do not follow; one prefetch per column keeps misses in flight */ \
      __builtin_prefetch(a.P + r * n + i0 + 2 * (LANES), 0, 3);                                  \
      __builtin_prefetch(a.P + (r + 16) * n + i0, 0, 3);                                         \
      const double* f = a.phi_h + r * h + g0;                                                    \
      for (int k = 0; k < KB; ++k) acc[k] += p * f[k];                                           \
      if constexpr (kFused) {                                                                    \
        __builtin_prefetch(a.next + r * n + i0 + 2 * (LANES), 1, 3);                             \
        const V o = (di * a.d[r]) * p; /* d_i d_r first: the same product for (r, i) */          \
        *reinterpret_cast<V*>(a.next + r * n + i0) = o;                                          \
        bad |= ((U)o & kExponent) + kExponentUnit;                                               \
      }                                                                                          \
    }                                                                                            \
    for (int k = 0; k < KB; ++k) *reinterpret_cast<V*>(a.tt + (g0 + k) * n + i0) = acc[k];       \
    std::uint64_t any = 0;                                                                       \
    for (int l = 0; l < (LANES); ++l) any |= bad[l];                                             \
    return any & kSign;                                                                          \
  }                                                                                              \
                                                                                                 \
  /* One row (the rows left over after whole vectors), kb <= KBMAX head rows from g0. */         \
  ATTR std::uint64_t NAME##Row(const TailKernelArgs& a, Eigen::Index i, Eigen::Index g0, int kb, \
                               bool fused, Eigen::Index r0, Eigen::Index r1) {                   \
    const Eigen::Index n = a.n, h = a.h;                                                         \
    double acc[KBMAX] = {};                                                                      \
    if (r0 > 0)                                                                                  \
      for (int k = 0; k < kb; ++k) acc[k] = a.tt[(g0 + k) * n + i];                              \
    const double di = a.d[i];                                                                    \
    std::uint64_t bad = 0;                                                                       \
    for (Eigen::Index r = r0; r < r1; ++r) {                                                     \
      const double p = a.P[r * n + i];                                                           \
      const double* f = a.phi_h + r * h + g0;                                                    \
      for (int k = 0; k < kb; ++k) acc[k] += p * f[k];                                           \
      if (fused) {                                                                               \
        const double o = (di * a.d[r]) * p;                                                      \
        a.next[r * n + i] = o;                                                                   \
        bad |= (std::bit_cast<std::uint64_t>(o) & kExponent) + kExponentUnit;                    \
      }                                                                                          \
    }                                                                                            \
    for (int k = 0; k < kb; ++k) a.tt[(g0 + k) * n + i] = acc[k];                                \
    return bad & kSign;                                                                          \
  }                                                                                              \
                                                                                                 \
  ATTR std::uint64_t NAME##Dispatch(const TailKernelArgs& a, Eigen::Index i0, Eigen::Index g0,   \
                                    int kb, bool fused, Eigen::Index r0, Eigen::Index r1) {      \
    switch (kb) {                                                                                \
      COVPROP_TAIL_CASE(NAME, 0) COVPROP_TAIL_CASE(NAME, 1) COVPROP_TAIL_CASE(NAME, 2)           \
      COVPROP_TAIL_CASE(NAME, 3) COVPROP_TAIL_CASE(NAME, 4) COVPROP_TAIL_CASE(NAME, 5)           \
      COVPROP_TAIL_CASE(NAME, 6) COVPROP_TAIL_CASE(NAME, 7) COVPROP_TAIL_CASE(NAME, 8)           \
      COVPROP_TAIL_CASE(NAME, 9) COVPROP_TAIL_CASE(NAME, 10) COVPROP_TAIL_CASE(NAME, 11)         \
      COVPROP_TAIL_CASE(NAME, 12)                                                                \
      default:                                                                                   \
        return kSign; /* unreachable: kb <= KBMAX <= 12 */                                       \
    }                                                                                            \
  }                                                                                              \
                                                                                                 \
  ATTR bool NAME(const TailKernelArgs& a, Eigen::Index i0, Eigen::Index i1, Eigen::Index r0,      \
                 Eigen::Index r1) {                                                              \
    std::uint64_t bad = 0;                                                                       \
    for (Eigen::Index i = i0; i < i1;) {                                                         \
      const bool whole = i + (LANES) <= i1; /* a whole vector of rows, else one row */           \
      for (Eigen::Index g0 = 0; g0 == 0 || g0 < a.h; g0 += KBMAX) {                              \
        const int kb = static_cast<int>(std::min<Eigen::Index>(KBMAX, a.h - g0));                \
        bad |= whole ? NAME##Dispatch(a, i, g0, kb, g0 == 0, r0, r1)                             \
                     : NAME##Row(a, i, g0, kb, g0 == 0, r0, r1);                                 \
      }                                                                                          \
      i += whole ? (LANES) : 1;                                                                  \
    }                                                                                            \
    return bad == 0;                                                                             \
  }

#define COVPROP_TAIL_CASE(NAME, KB) \
  case KB:                          \
    return fused ? NAME##Vector<KB, true>(a, i0, g0, r0, r1)                 \
                 : NAME##Vector<KB, false>(a, i0, g0, r0, r1);

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
COVPROP_TAIL_KERNEL(Avx512Rows, __attribute__((target("avx512f,avx2,fma"))), 8, 12)
COVPROP_TAIL_KERNEL(Avx2Rows, __attribute__((target("avx2,fma"))), 4, 8)
COVPROP_TAIL_KERNEL(BaselineRows, , 2, 8)
#else
COVPROP_TAIL_KERNEL(BaselineRows, , 2, 8)
#endif

#undef COVPROP_TAIL_CASE
#undef COVPROP_TAIL_KERNEL
#undef COVPROP_NO_FAKE_STACK

struct Choice {
  TailRowsKernel kernel;
  const char* name;
  Eigen::Index lanes;
};

Choice Choose() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("fma"))
    return {&Avx512Rows, "avx512", 8};
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
    return {&Avx2Rows, "avx2", 4};
#endif
  return {&BaselineRows, "baseline", 2};
}

const Choice& Chosen() {
  static const Choice choice = Choose();
  return choice;
}

}  // namespace

TailRowsKernel SelectTailRowsKernel() { return Chosen().kernel; }
const char* TailRowsKernelName() { return Chosen().name; }
Eigen::Index TailRowsKernelLanes() { return Chosen().lanes; }

}  // namespace covprop::internal
