#include "covprop/solvers/internal/diagonal_tail_kernel.hpp"

#include <algorithm>
#include <bit>
#include <cstring>

// One body per kernel, compiled three times with different target attributes (GCC/Clang vector
// extensions, so no intrinsics and no per-ISA code): AVX-512 (8 lanes), AVX2+FMA (4 lanes) and
// the x86-64 baseline SSE2 (2 lanes). The variant is chosen once from the CPU. All variants sum
// over r in the same order, so a row's result does not depend on how rows are split into tasks.

namespace covprop::internal {
namespace {

constexpr std::uint64_t kExponent = 0x7ff0000000000000ULL;
constexpr std::uint64_t kExponentUnit = 0x0010000000000000ULL;  // carries into the sign bit
constexpr std::uint64_t kSign = 0x8000000000000000ULL;          // iff the exponent is all ones

// Lane permutations of an L x L transpose in registers. Stage s (1, 2, 4, ... < L) swaps bit s
// of the row index with bit s of the lane index: for rows x = r[j], y = r[j + s] (j & s == 0)
// the new r[j] is lane l of x if l & s == 0, else lane l - s of y ("lo"), and the new r[j + s]
// lane l + s of x if l & s == 0, else lane l of y ("hi"). Index >= L selects from y.
struct Perm {
  std::uint64_t lo[8] = {};
  std::uint64_t hi[8] = {};
};
constexpr Perm MakePerm(int lanes, int s) {
  Perm p;
  for (int l = 0; l < lanes; ++l) {
    p.lo[l] = static_cast<std::uint64_t>((l & s) ? lanes + l - s : l);
    p.hi[l] = static_cast<std::uint64_t>((l & s) ? lanes + l : l + s);
  }
  return p;
}
// Lane l <- lane l ^ w (w = 1, 2, 4): the halving steps of a horizontal sum (in .lo).
constexpr Perm MakeSwap(int lanes, int w) {
  Perm p;
  for (int l = 0; l < lanes; ++l) p.lo[l] = static_cast<std::uint64_t>((l ^ w) % lanes);
  return p;
}
// Lanes l > c of column c of a diagonal tile: its strict lower part.
struct LowerMasks {
  std::uint64_t m[8][8] = {};
};
constexpr LowerMasks MakeLowerMasks() {
  LowerMasks t;
  for (int c = 0; c < 8; ++c)
    for (int l = 0; l < 8; ++l) t.m[c][l] = l > c ? ~std::uint64_t{0} : 0;
  return t;
}
constexpr LowerMasks kLowerMasks = MakeLowerMasks();

// AddressSanitizer's use-after-return mode moves locals to a "fake stack" aligned to 32 bytes,
// while the compiler spills the accumulator array with 64-byte aligned AVX-512 stores: a fault
// in sanitizer builds only. The vector kernels (plain loads and stores of their arguments'
// arrays, checked by the callers' tests) are therefore not instrumented.
#define COVPROP_NO_FAKE_STACK __attribute__((no_sanitize_address))
// Lane permutations with a mask vector: GCC's __builtin_shuffle (two operands: indices modulo
// 2 lanes; one operand: modulo lanes). Clang has no run-time-mask form, so there it is a lane
// loop over the constant tables (the sanitizer/fuzzing builds; GCC is the production compiler).
#if defined(__clang__)
#define COVPROP_SHUFFLE2(out, x, y, m, lanes)                                     \
  do {                                                                           \
    for (int l_ = 0; l_ < (lanes); ++l_) {                                       \
      const int k_ = static_cast<int>((m)[l_] % (2 * (lanes)));                  \
      (out)[l_] = k_ < (lanes) ? (x)[k_] : (y)[k_ - (lanes)];                    \
    }                                                                            \
  } while (0)
#define COVPROP_SHUFFLE1(out, x, m, lanes)                                        \
  do {                                                                           \
    for (int l_ = 0; l_ < (lanes); ++l_)                                         \
      (out)[l_] = (x)[static_cast<int>((m)[l_] % (lanes))];                      \
  } while (0)
#else
#define COVPROP_SHUFFLE2(out, x, y, m, lanes) ((out) = __builtin_shuffle((x), (y), (m)))
#define COVPROP_SHUFFLE1(out, x, m, lanes) ((out) = __builtin_shuffle((x), (m)))
#endif
// Loops over the accumulator array fully unrolled: an array indexed in a loop would live in
// memory (zeroed with rep stos on every call).
#define COVPROP_UNROLL _Pragma("GCC unroll 16")

#define COVPROP_TAIL_KERNEL(NAME, ATTR, LANES, KBMAX)                                            \
  typedef double NAME##V __attribute__((vector_size((LANES) * 8), aligned(8), may_alias));       \
  typedef std::uint64_t NAME##U                                                                  \
      __attribute__((vector_size((LANES) * 8), aligned(8), may_alias));                          \
  /* Register values (accumulators): without may_alias, so they need not live in memory. */      \
  typedef double NAME##R __attribute__((vector_size((LANES) * 8)));                              \
                                                                                                 \
  /* Vector path: rows [i0, i0 + LANES), head rows [g0, g0 + KB); with kFused also the */        \
  /* elementwise part next(i, r) = (d_i d_r) P(i, r). The first `skip` lanes were finished by */  \
  /* the previous vector (an overlapping last vector): their tt is kept, their next entries */   \
  /* are rewritten with the same bits. Returns the sign bit set when a written value is not */   \
  /* finite. */                                                                                  \
  template <int KB, bool kFused, bool kPrefetch>                                                 \
  ATTR COVPROP_NO_FAKE_STACK std::uint64_t NAME##Vector(const TailKernelArgs& a,                \
                                                        Eigen::Index i0, Eigen::Index g0,        \
                                                        Eigen::Index r0, Eigen::Index r1,        \
                                                        int skip) {                              \
    typedef NAME##V V;                                                                           \
    typedef NAME##U U;                                                                           \
    const Eigen::Index n = a.n, h = a.h;                                                         \
    NAME##R acc[KB > 0 ? KB : 1];                                                                \
    if (r0 == 0) {                                                                               \
      COVPROP_UNROLL for (int k = 0; k < KB; ++k) acc[k] = NAME##R{};                              \
    } else {                                                                                     \
      COVPROP_UNROLL for (int k = 0; k < KB; ++k)                                                  \
        acc[k] = *reinterpret_cast<const V*>(a.tt + (g0 + k) * n + i0);                          \
    }                                                                                            \
    const V di = *reinterpret_cast<const V*>(a.d + i0);                                          \
    U bad = U{};                                                                                 \
    for (Eigen::Index r = r0; r < r1; ++r) {                                                     \
      const V p = *reinterpret_cast<const V*>(a.P + r * n + i0);                                 \
      if constexpr (kPrefetch) {                                                                 \
        /* The next vector's piece of this column: the sweeps go across pages (stride n), */    \
        /* which the hardware prefetchers do not follow; one prefetch per column keeps */       \
        /* misses in flight */                                                                   \
        __builtin_prefetch(a.P + r * n + i0 + 2 * (LANES), 0, 3);                                \
        __builtin_prefetch(a.P + (r + 16) * n + i0, 0, 3);                                       \
      }                                                                                          \
      const double* f = a.phi_h + r * h + g0;                                                    \
      COVPROP_UNROLL for (int k = 0; k < KB; ++k) acc[k] += p * f[k];                              \
      if constexpr (kFused) {                                                                    \
        if constexpr (kPrefetch) __builtin_prefetch(a.next + r * n + i0 + 2 * (LANES), 1, 3);    \
        const V o = (di * a.d[r]) * p; /* d_i d_r first: the same product for (r, i) */          \
        *reinterpret_cast<V*>(a.next + r * n + i0) = o;                                          \
        bad |= ((U)o & kExponent) + kExponentUnit;                                               \
      }                                                                                          \
    }                                                                                            \
    if (skip > 0) { /* keep the finished lanes' tt (this pass would count r0..r1 twice) */       \
      U keep;                                                                                    \
      for (int l = 0; l < (LANES); ++l) keep[l] = l < skip ? ~std::uint64_t{0} : 0;              \
      COVPROP_UNROLL for (int k = 0; k < KB; ++k) {                                                \
        const U old = *reinterpret_cast<const U*>(a.tt + (g0 + k) * n + i0);                     \
        acc[k] = (NAME##R)((old & keep) | ((U)acc[k] & ~keep));                                  \
      }                                                                                          \
    }                                                                                            \
    COVPROP_UNROLL for (int k = 0; k < KB; ++k)                                                    \
      *reinterpret_cast<V*>(a.tt + (g0 + k) * n + i0) = acc[k];                                    \
    if (r1 == n) { /* T is complete: the head columns next(i, H_k) = T^T_ik d_i + Qd_{H_k i} */  \
      COVPROP_UNROLL for (int k = 0; k < KB; ++k) {                                                \
        const V o = acc[k] * di + *reinterpret_cast<const V*>(a.qht + (g0 + k) * n + i0);        \
        *reinterpret_cast<V*>(a.next + a.head[g0 + k] * n + i0) = o;                             \
        bad |= ((U)o & kExponent) + kExponentUnit;                                               \
      }                                                                                          \
    }                                                                                            \
    std::uint64_t any = 0;                                                                       \
    for (int l = 0; l < (LANES); ++l) any |= bad[l];                                             \
    return any & kSign;                                                                          \
  }                                                                                              \
                                                                                                 \
  /* One row (ranges shorter than a vector), kb <= KBMAX head rows from g0. */                   \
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
    if (r1 == n)                                                                                 \
      for (int k = 0; k < kb; ++k) {                                                             \
        const double o = acc[k] * di + a.qht[(g0 + k) * n + i];                                  \
        a.next[a.head[g0 + k] * n + i] = o;                                                      \
        bad |= (std::bit_cast<std::uint64_t>(o) & kExponent) + kExponentUnit;                    \
      }                                                                                          \
    return bad & kSign;                                                                          \
  }                                                                                              \
                                                                                                 \
  ATTR std::uint64_t NAME##Dispatch(const TailKernelArgs& a, Eigen::Index i0, Eigen::Index g0,   \
                                    int kb, bool fused, Eigen::Index r0, Eigen::Index r1,        \
                                    int skip) {                                                  \
    const bool pf = a.prefetch;                                                                  \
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
  ATTR std::uint64_t NAME##Groups(const TailKernelArgs& a, Eigen::Index i, Eigen::Index r0,      \
                                  Eigen::Index r1, int skip) {                                   \
    std::uint64_t bad = 0;                                                                       \
    for (Eigen::Index g0 = 0; g0 == 0 || g0 < a.h; g0 += KBMAX) {                                \
      const int kb = static_cast<int>(std::min<Eigen::Index>(KBMAX, a.h - g0));                  \
      bad |= NAME##Dispatch(a, i, g0, kb, g0 == 0, r0, r1, skip);                                \
    }                                                                                            \
    return bad;                                                                                  \
  }                                                                                              \
                                                                                                 \
  ATTR bool NAME(const TailKernelArgs& a, Eigen::Index i0, Eigen::Index i1, Eigen::Index r0,      \
                 Eigen::Index r1) {                                                              \
    std::uint64_t bad = 0;                                                                       \
    Eigen::Index i = i0;                                                                         \
    for (; i + (LANES) <= i1; i += (LANES)) bad |= NAME##Groups(a, i, r0, r1, 0);                \
    if (i < i1 && i1 - i0 >= (LANES)) {                                                          \
      /* The rest as one vector ending at i1, overlapping rows this call finished. */            \
      bad |= NAME##Groups(a, i1 - (LANES), r0, r1, static_cast<int>(i - (i1 - (LANES))));        \
    } else {                                                                                     \
      for (; i < i1; ++i)                                                                        \
        for (Eigen::Index g0 = 0; g0 == 0 || g0 < a.h; g0 += KBMAX) {                            \
          const int kb = static_cast<int>(std::min<Eigen::Index>(KBMAX, a.h - g0));              \
          bad |= NAME##Row(a, i, g0, kb, g0 == 0, r0, r1);                                       \
        }                                                                                        \
    }                                                                                            \
    return bad == 0;                                                                             \
  }                                                                                              \
                                                                                                 \
  /* In-register transpose of r[0..LANES) (r[c][l] <- r[l][c]). */                               \
  ATTR __attribute__((always_inline)) inline void NAME##Transpose(NAME##V* r) {                  \
    static constexpr Perm kPerm[3] = {MakePerm(LANES, 1), MakePerm(LANES, 2),                    \
                                      MakePerm(LANES, 4)};                                       \
    int stage = 0;                                                                               \
    for (int s = 1; s < (LANES); s *= 2, ++stage) {                                              \
      NAME##U lo, hi;                                                                            \
      std::memcpy(&lo, kPerm[stage].lo, sizeof lo);                                              \
      std::memcpy(&hi, kPerm[stage].hi, sizeof hi);                                              \
      for (int j = 0; j < (LANES); ++j)                                                          \
        if (!(j & s)) {                                                                          \
          const NAME##V x = r[j], y = r[j + s];                                                  \
          COVPROP_SHUFFLE2(r[j], x, y, lo, (LANES));                                             \
          COVPROP_SHUFFLE2(r[j + s], x, y, hi, (LANES));                                         \
        }                                                                                        \
    }                                                                                            \
  }                                                                                              \
                                                                                                 \
  ATTR COVPROP_NO_FAKE_STACK void NAME##Mirror(double* P, Eigen::Index n) {                      \
    typedef NAME##V V;                                                                           \
    typedef NAME##U U;                                                                           \
    const Eigen::Index nf = n - n % (LANES);                                                     \
    for (Eigen::Index jb = 0; jb < nf; jb += (LANES)) {                                          \
      { /* diagonal tile: its strict lower part from its transpose */                            \
        V t[LANES], x[LANES];                                                                    \
        for (int c = 0; c < (LANES); ++c)                                                        \
          x[c] = t[c] = *reinterpret_cast<const V*>(P + (jb + c) * n + jb);                      \
        NAME##Transpose(x);                                                                      \
        U diff = U{};                                                                            \
        U low[LANES];                                                                            \
        for (int c = 0; c < (LANES); ++c) {                                                      \
          std::memcpy(&low[c], kLowerMasks.m[c], sizeof(U));                                     \
          diff |= ((U)t[c] ^ (U)x[c]) & low[c];                                                  \
        }                                                                                        \
        std::uint64_t any = 0;                                                                   \
        for (int l = 0; l < (LANES); ++l) any |= diff[l];                                        \
        if (any)                                                                                 \
          for (int c = 0; c < (LANES); ++c)                                                      \
            *reinterpret_cast<V*>(P + (jb + c) * n + jb) =                                       \
                (V)(((U)x[c] & low[c]) | ((U)t[c] & ~low[c]));                                   \
      }                                                                                          \
      for (Eigen::Index ib = jb + (LANES); ib < nf; ib += (LANES)) {                             \
        /* lower tile rows ib.., columns jb..; its mirror rows jb.., columns ib.. */             \
        V lo[LANES], up[LANES];                                                                  \
        for (int c = 0; c < (LANES); ++c) {                                                      \
          lo[c] = *reinterpret_cast<const V*>(P + (jb + c) * n + ib);                            \
          up[c] = *reinterpret_cast<const V*>(P + (ib + c) * n + jb);                            \
        }                                                                                        \
        NAME##Transpose(up);                                                                     \
        U diff = U{};                                                                            \
        for (int c = 0; c < (LANES); ++c) diff |= (U)lo[c] ^ (U)up[c];                           \
        std::uint64_t any = 0;                                                                   \
        for (int l = 0; l < (LANES); ++l) any |= diff[l];                                        \
        if (any)                                                                                 \
          for (int c = 0; c < (LANES); ++c) *reinterpret_cast<V*>(P + (jb + c) * n + ib) = up[c]; \
      }                                                                                          \
    }                                                                                            \
    const int rest = static_cast<int>(n - nf); /* the last rows, fewer than a vector */          \
    if (rest > 0) {                                                                              \
      for (Eigen::Index jb = 0; jb < nf; jb += (LANES)) {                                        \
        /* rows nf.. of columns jb..: their mirror is rows jb.. of the columns nf.. (whole */   \
        /* vectors); the lower pieces are read as whole vectors too (running into the next */   \
        /* column, which exists: jb + c < nf <= n - 1) and compared on their first lanes. */   \
        V up[LANES];                                                                             \
        for (int c = 0; c < (LANES); ++c)                                                        \
          up[c] = c < rest ? *reinterpret_cast<const V*>(P + (nf + c) * n + jb) : V{};           \
        NAME##Transpose(up);                                                                     \
        U diff = U{};                                                                            \
        U first;                                                                                 \
        for (int l = 0; l < (LANES); ++l) first[l] = l < rest ? ~std::uint64_t{0} : 0;           \
        for (int c = 0; c < (LANES); ++c)                                                        \
          diff |= ((U)(*reinterpret_cast<const V*>(P + (jb + c) * n + nf)) ^ (U)up[c]) & first;  \
        std::uint64_t any = 0;                                                                   \
        for (int l = 0; l < (LANES); ++l) any |= diff[l];                                        \
        if (any)                                                                                 \
          for (int c = 0; c < (LANES); ++c)                                                      \
            for (int l = 0; l < rest; ++l) P[(jb + c) * n + nf + l] = up[c][l];                  \
      }                                                                                          \
      for (Eigen::Index i = nf + 1; i < n; ++i) /* the corner */                                 \
        for (Eigen::Index j = nf; j < i; ++j)                                                    \
          if (std::bit_cast<std::uint64_t>(P[j * n + i]) !=                                      \
              std::bit_cast<std::uint64_t>(P[i * n + j]))                                        \
            P[j * n + i] = P[i * n + j];                                                         \
    }                                                                                            \
  }                                                                                              \
                                                                                                 \
  /* Sum of the lanes, by halves (a fixed order), in registers. */                               \
  ATTR __attribute__((always_inline)) inline double NAME##Sum(NAME##V v) {                       \
    static constexpr Perm kSwap[3] = {MakeSwap(LANES, 1), MakeSwap(LANES, 2),                    \
                                      MakeSwap(LANES, 4)};                                       \
    for (int w = (LANES) / 2, st = (LANES) == 8 ? 2 : (LANES) == 4 ? 1 : 0; w >= 1;              \
         w /= 2, --st) {                                                                         \
      NAME##U m;                                                                                 \
      std::memcpy(&m, kSwap[st].lo, sizeof m);                                                   \
      NAME##V t;                                                                                 \
      COVPROP_SHUFFLE1(t, v, m, (LANES));                                                        \
      v += t;                                                                                    \
    }                                                                                            \
    return v[0];                                                                                 \
  }                                                                                              \
                                                                                                 \
  /* TA x TB tile of the head product: rows a0.., columns b0.. of phh. */                        \
  template <int TA, int TB>                                                                      \
  ATTR COVPROP_NO_FAKE_STACK void NAME##HeadTile(const double* tt, const double* pht,            \
                                                 Eigen::Index n, Eigen::Index h,                 \
                                                 Eigen::Index a0, Eigen::Index b0,               \
                                                 double* phh) {                                  \
    typedef NAME##V V;                                                                           \
    V s[TA][TB];                                                                                 \
    Eigen::Index i = 0;                                                                          \
    if (n >= (LANES)) { /* the first vector initializes the sums (no zeroed array) */            \
      V x[TA], y[TB];                                                                            \
      for (int p = 0; p < TA; ++p) x[p] = *reinterpret_cast<const V*>(tt + (a0 + p) * n);        \
      for (int q = 0; q < TB; ++q) y[q] = *reinterpret_cast<const V*>(pht + (b0 + q) * n);       \
      for (int p = 0; p < TA; ++p)                                                               \
        for (int q = 0; q < TB; ++q) s[p][q] = x[p] * y[q];                                      \
      i = (LANES);                                                                               \
    } else {                                                                                     \
      for (int p = 0; p < TA; ++p)                                                               \
        for (int q = 0; q < TB; ++q) s[p][q] = V{};                                              \
    }                                                                                            \
    for (; i + (LANES) <= n; i += (LANES)) {                                                     \
      V x[TA], y[TB];                                                                            \
      for (int p = 0; p < TA; ++p) x[p] = *reinterpret_cast<const V*>(tt + (a0 + p) * n + i);    \
      for (int q = 0; q < TB; ++q) y[q] = *reinterpret_cast<const V*>(pht + (b0 + q) * n + i);   \
      for (int p = 0; p < TA; ++p)                                                               \
        for (int q = 0; q < TB; ++q) s[p][q] += x[p] * y[q];                                     \
    }                                                                                            \
    if (i < n && n >= (LANES)) {                                                                 \
      /* The last n % LANES entries: one vector ending at n, its first lanes (done above) */    \
      /* zeroed in tt (pht is finite: 0 * pht adds nothing). */                                  \
      typedef NAME##U U;                                                                         \
      const Eigen::Index i1 = n - (LANES);                                                       \
      U fresh;                                                                                   \
      for (int l = 0; l < (LANES); ++l) fresh[l] = i1 + l >= i ? ~std::uint64_t{0} : 0;          \
      V x[TA], y[TB];                                                                            \
      for (int p = 0; p < TA; ++p)                                                               \
        x[p] = (V)(*reinterpret_cast<const U*>(tt + (a0 + p) * n + i1) & fresh);                 \
      for (int q = 0; q < TB; ++q) y[q] = *reinterpret_cast<const V*>(pht + (b0 + q) * n + i1);  \
      for (int p = 0; p < TA; ++p)                                                               \
        for (int q = 0; q < TB; ++q) s[p][q] += x[p] * y[q];                                     \
      i = n;                                                                                     \
    }                                                                                            \
    for (int p = 0; p < TA; ++p)                                                                 \
      for (int q = 0; q < TB; ++q) {                                                             \
        double v = NAME##Sum(s[p][q]);                                                           \
        for (Eigen::Index t = i; t < n; ++t) v += tt[(a0 + p) * n + t] * pht[(b0 + q) * n + t];  \
        phh[(b0 + q) * h + a0 + p] = v;                                                          \
      }                                                                                          \
  }                                                                                              \
                                                                                                 \
  ATTR void NAME##HeadProduct(const double* tt, const double* pht, Eigen::Index n,               \
                              Eigen::Index h, double* phh) {                                     \
    for (Eigen::Index a0 = 0; a0 < h; a0 += 3)                                                   \
      for (Eigen::Index b0 = a0; b0 < h; b0 += 3) { /* tiles on and above the diagonal */        \
        const int ta = static_cast<int>(std::min<Eigen::Index>(3, h - a0));                      \
        const int tb = static_cast<int>(std::min<Eigen::Index>(3, h - b0));                      \
        switch (ta * 4 + tb) {                                                                   \
          case 5: NAME##HeadTile<1, 1>(tt, pht, n, h, a0, b0, phh); break;                       \
          case 6: NAME##HeadTile<1, 2>(tt, pht, n, h, a0, b0, phh); break;                       \
          case 7: NAME##HeadTile<1, 3>(tt, pht, n, h, a0, b0, phh); break;                       \
          case 9: NAME##HeadTile<2, 1>(tt, pht, n, h, a0, b0, phh); break;                       \
          case 10: NAME##HeadTile<2, 2>(tt, pht, n, h, a0, b0, phh); break;                      \
          case 11: NAME##HeadTile<2, 3>(tt, pht, n, h, a0, b0, phh); break;                      \
          case 13: NAME##HeadTile<3, 1>(tt, pht, n, h, a0, b0, phh); break;                      \
          case 14: NAME##HeadTile<3, 2>(tt, pht, n, h, a0, b0, phh); break;                      \
          default: NAME##HeadTile<3, 3>(tt, pht, n, h, a0, b0, phh); break;                      \
        }                                                                                        \
      }                                                                                          \
  }

#define COVPROP_TAIL_CASE(NAME, KB)                                                     \
  case KB:                                                                              \
    return fused ? (pf ? NAME##Vector<KB, true, true>(a, i0, g0, r0, r1, skip)          \
                       : NAME##Vector<KB, true, false>(a, i0, g0, r0, r1, skip))        \
                 : (pf ? NAME##Vector<KB, false, true>(a, i0, g0, r0, r1, skip)         \
                       : NAME##Vector<KB, false, false>(a, i0, g0, r0, r1, skip));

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
#undef COVPROP_SHUFFLE1
#undef COVPROP_SHUFFLE2
#undef COVPROP_UNROLL

struct Table {
  TailKernels all[3];
  int count = 0;
};

Table Choose() {
  Table t;
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("fma"))
    t.all[t.count++] = {&Avx512Rows, &Avx512RowsMirror, &Avx512RowsHeadProduct, "avx512", 8};
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
    t.all[t.count++] = {&Avx2Rows, &Avx2RowsMirror, &Avx2RowsHeadProduct, "avx2", 4};
#endif
  t.all[t.count++] = {&BaselineRows, &BaselineRowsMirror, &BaselineRowsHeadProduct, "baseline", 2};
  return t;
}

const Table& Chosen() {
  static const Table table = Choose();
  return table;
}

}  // namespace

const TailKernels& SelectTailKernels() { return Chosen().all[0]; }
const TailKernels* AvailableTailKernels(int* count) {
  if (count) *count = Chosen().count;
  return Chosen().all;
}
TailRowsKernel SelectTailRowsKernel() { return SelectTailKernels().rows; }
const char* TailRowsKernelName() { return SelectTailKernels().name; }
Eigen::Index TailRowsKernelLanes() { return SelectTailKernels().lanes; }

}  // namespace covprop::internal
