// The streaming engine of the overlapping Allan variance (docs/allan.md#data): no phase array.
// The second differences at factor m need theta at k, k + m and k + 2m; the terms k are taken in
// steps of kStep, and for each step the phase windows [k0 + d, k1 + d) of every offset
// d in {0, m, 2m} are rebuilt from the mapped samples. Offsets closer than kMergeSpan share one
// window ("region"). Each region's cursor carries the long double base of its first block and
// advances it by the block totals in block order, so every phase value has the bits of the phase
// array's (allan_data.cpp), whichever cursor computes it. Memory: O(regions x kStep) doubles per
// thread, independent of N.
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "allan_phase.hpp"
#include "covprop/core/cancel.hpp"

namespace covprop::allan_detail {
namespace {

constexpr size_t kStepChunks = 4;              // chunks of terms per step
constexpr size_t kStep = kStepChunks * kChunk;  // terms per step
constexpr size_t kMergeSpan = kStep;           // offsets within this of a region's first share it
constexpr size_t kPassBlocks = 1024;           // blocks per parallel round of the base pass
constexpr size_t kRounds = 16;                 // progress and cancellation points

// A window of phase values: offsets [first, last] of the terms k of the step.
struct StreamRegion {
  size_t first = 0, last = 0;
  size_t terms = 0;  // the largest number of terms of a factor using it (inactive beyond)
};

// What every piece shares.
struct StreamPlan {
  size_t n = 0, blocks = 0, chunks = 0, na = 0, nt = 0;
  std::vector<size_t> m, terms;
  std::vector<StreamRegion> regions;
  std::vector<size_t> level_region;  // [3 i + j]: the region of offset j m_i
  std::vector<std::vector<size_t>> levels_after;  // [g]: factors whose windows end at region g
  std::vector<size_t> capacity;     // doubles of region g's buffer
};

// Where a piece starting at term k begins region g: the block of its first phase value.
size_t StreamStartBlock(const StreamPlan& p, size_t k, size_t g) {
  return std::min((k + p.regions[g].first) / kBlock, p.blocks - 1);
}

StreamPlan MakeStreamPlan(size_t n, size_t na, const std::vector<long long>& ms) {
  StreamPlan p;
  p.n = n;
  p.na = na;
  p.nt = ms.size();
  p.blocks = (n + kBlock - 1) / kBlock;
  for (long long m : ms) {
    p.m.push_back(static_cast<size_t>(m));
    p.terms.push_back(n + 1 - 2 * static_cast<size_t>(m));
  }
  p.chunks = (p.terms[0] + kChunk - 1) / kChunk;  // m[0] is the smallest
  std::vector<size_t> d = {0};
  for (size_t m : p.m) d.insert(d.end(), {m, 2 * m});
  std::sort(d.begin(), d.end());
  d.erase(std::unique(d.begin(), d.end()), d.end());
  for (size_t x : d)
    if (p.regions.empty() || x - p.regions.back().first > kMergeSpan)
      p.regions.push_back({x, x, 0});
    else
      p.regions.back().last = x;
  auto region_of = [&](size_t x) {
    size_t g = 0;
    while (g + 1 < p.regions.size() && p.regions[g + 1].first <= x) ++g;
    return g;
  };
  p.levels_after.resize(p.regions.size());
  for (size_t i = 0; i < p.nt; ++i) {
    for (size_t j = 0; j < 3; ++j) {
      const size_t g = region_of(j * p.m[i]);
      p.level_region.push_back(g);
      p.regions[g].terms = std::max(p.regions[g].terms, p.terms[i]);
    }
    p.levels_after[p.level_region[3 * i + 2]].push_back(i);
  }
  for (const StreamRegion& r : p.regions)
    p.capacity.push_back(((kStep + r.last - r.first) / kBlock + 3) * kBlock + 1);
  return p;
}

// A region's cursor: the long double base of block `block`, per axis.
struct StreamCursor {
  size_t block = 0;
  std::vector<long double> base;
};

// One piece of the terms (a contiguous range of chunks) and its state between rounds.
struct StreamPiece {
  size_t chunk_begin = 0, chunk_end = 0, next = 0;  // next: the first chunk not yet done
  std::vector<StreamCursor> cursor;                 // [g]
  std::vector<AllanExactSum> sums;                       // [a * nt + i]
};

// Per-thread buffers: one window per region, and the bases of its blocks.
struct StreamScratch {
  std::vector<std::vector<double>> window;
  std::vector<long double> bases;
};

// Rebuilds region g's window for the step's terms up to k1 of axis a into w (w[0] is the phase at
// cursor.block * kBlock) and moves the cursor to the block where the next step's window starts.
void StreamWindow(const StreamPlan& p, const SampleView<float>& v, const std::vector<double>& off,
                  double scale, size_t a, size_t g, size_t k1, StreamCursor* cursor,
                  double* w, std::vector<long double>* bases) {
  const StreamRegion& r = p.regions[g];
  const size_t end = std::min(k1 + r.last, p.n + 1);  // one past the last phase index needed
  const size_t fb = cursor->block, lb = std::min((end - 1) / kBlock, p.blocks - 1);
  bases->resize(lb - fb + 2);
  long double s = cursor->base[a];
  for (size_t b = fb; b <= lb; ++b) {
    (*bases)[b - fb] = s;
    const size_t lo = b * kBlock, rows = std::min(kBlock, p.n - lo);
    const double base = static_cast<double>(s);
    const double total = BlockPhase(v.data + lo * v.stride + v.offset[a], v.stride, rows, off[a],
                                    scale, base, w + (lo - fb * kBlock));
    if (b + 1 == p.blocks) w[p.n - fb * kBlock] = base + total;  // theta_N, as the array's
    s += total;
  }
  (*bases)[lb - fb + 1] = s;
  const size_t next = StreamStartBlock(p, k1, g);
  cursor->base[a] = (*bases)[next - fb];
  if (a + 1 == p.na) cursor->block = next;
}

// Terms [k0, k1) of one piece (k0 a multiple of kChunk): every axis, region and factor.
void StreamStep(const StreamPlan& p, const SampleView<float>& v, const std::vector<double>& off,
                double scale, size_t c0, size_t c1, StreamPiece* piece, StreamScratch* scratch) {
  const size_t k0 = c0 * kChunk, k1 = c1 * kChunk;
  const size_t ng = p.regions.size();
  std::vector<size_t> start(ng);  // block of each region's window
  for (size_t g = 0; g < ng; ++g) start[g] = piece->cursor[g].block;
  for (size_t a = 0; a < p.na; ++a)
    for (size_t g = 0; g < ng; ++g) {
      if (k0 >= p.regions[g].terms) continue;  // no factor using it has terms left
      // The cursor's block moves on after the last axis only (StreamWindow).
      StreamWindow(p, v, off, scale, a, g, k1, &piece->cursor[g], scratch->window[g].data(),
                   &scratch->bases);
      for (size_t i : p.levels_after[g])
        for (size_t c = c0; c < c1; ++c) {
          const size_t kc = c * kChunk;
          if (kc >= p.terms[i]) break;
          const size_t len = std::min(kChunk, p.terms[i] - kc);
          const double* w[3];
          for (size_t j = 0; j < 3; ++j) {
            const size_t h = p.level_region[3 * i + j];
            w[j] = scratch->window[h].data() + (kc + j * p.m[i] - start[h] * kBlock);
          }
          piece->sums[a * p.nt + i].Add(SquaredSecondDifferences(w[0], w[1], w[2], len));
        }
    }
}

}  // namespace

bool StreamingSecondDifferenceSums(const SampleView<float>& v, double scale,
                                   const std::vector<long long>& ms,
                                   const std::vector<std::string>& names,
                                   const std::function<void(double)>& progress,
                                   std::vector<double>* out) {
  const StreamPlan p = MakeStreamPlan(v.rows, v.offset.size(), ms);
  const std::vector<double> off = Offsets(v);
  // Pieces: more than threads (the last chunks have fewer factors left); the bits do not depend
  // on how many.
  const size_t threads = static_cast<size_t>(std::max(1, tbb::this_task_arena::max_concurrency()));
  const size_t np = std::max<size_t>(1, std::min(p.chunks, 4 * threads));
  std::vector<StreamPiece> pieces(np);
  for (size_t q = 0; q < np; ++q) {
    StreamPiece& pc = pieces[q];
    pc.chunk_begin = pc.next = p.chunks * q / np;
    pc.chunk_end = p.chunks * (q + 1) / np;
    pc.cursor.resize(p.regions.size());
    for (size_t g = 0; g < p.regions.size(); ++g) {
      pc.cursor[g].block = StreamStartBlock(p, pc.chunk_begin * kChunk, g);
      pc.cursor[g].base.assign(p.na, 0.0L);
    }
    pc.sums.resize(p.na * p.nt);
  }
  // The base pass: block totals in parallel, folded in block order in long double (as the
  // phase array's bases), keeping the bases where the cursors start; and the finiteness check.
  std::vector<size_t> need;
  for (const StreamPiece& pc : pieces)
    for (const StreamCursor& c : pc.cursor) need.push_back(c.block);
  std::sort(need.begin(), need.end());
  need.erase(std::unique(need.begin(), need.end()), need.end());
  std::vector<long double> need_base(need.size() * p.na), s(p.na, 0.0L);
  std::vector<double> total(kPassBlocks * p.na);
  std::vector<long long> bad(p.na, -1);
  size_t ni = 0;
  for (size_t b0 = 0; b0 < p.blocks; b0 += kPassBlocks) {
    if (CancellationRequested()) return false;
    const size_t b1 = std::min(p.blocks, b0 + kPassBlocks);
    tbb::parallel_for(b0, b1, [&](size_t b) {
      const size_t lo = b * kBlock, rows = std::min(kBlock, p.n - lo);
      for (size_t a = 0; a < p.na; ++a)
        total[(b - b0) * p.na + a] =
            BlockTotal(v.data + lo * v.stride + v.offset[a], v.stride, rows, off[a], scale);
    });
    for (size_t b = b0; b < b1; ++b) {
      for (; ni < need.size() && need[ni] == b; ++ni)
        for (size_t a = 0; a < p.na; ++a) need_base[ni * p.na + a] = s[a];
      for (size_t a = 0; a < p.na; ++a) {
        const double t = total[(b - b0) * p.na + a];
        if (!std::isfinite(t) && bad[a] < 0) bad[a] = static_cast<long long>(b);
        s[a] += t;
      }
    }
  }
  for (size_t a = 0; a < p.na; ++a)
    if (bad[a] >= 0)
      for (size_t r = static_cast<size_t>(bad[a]) * kBlock; r < p.n; ++r)
        if (!std::isfinite(static_cast<double>(v.data[r * v.stride + v.offset[a]])))
          ThrowNotFiniteSample(r, names[a]);
  for (StreamPiece& pc : pieces)
    for (StreamCursor& c : pc.cursor) {
      const size_t j = static_cast<size_t>(std::lower_bound(need.begin(), need.end(), c.block) -
                                           need.begin());
      for (size_t a = 0; a < p.na; ++a) c.base[a] = need_base[j * p.na + a];
    }
  if (progress) progress(0.1);
  tbb::enumerable_thread_specific<StreamScratch> scratch([&] {
    StreamScratch sc;
    for (size_t cap : p.capacity) sc.window.emplace_back(cap);
    return sc;
  });
  for (size_t round = 0; round < kRounds; ++round) {
    if (CancellationRequested()) return false;
    // Cancellation is also polled before every step (32768 terms), not only between rounds:
    // a round is 1/16 of the run (~2 s at 10^8). A cancelled run's sums are discarded, so
    // stopping a piece mid-round changes no bits of a completed one.
    tbb::parallel_for(size_t{0}, np, [&](size_t q) {
      StreamPiece& pc = pieces[q];
      const size_t span = pc.chunk_end - pc.chunk_begin;
      const size_t stop = pc.chunk_begin + span * (round + 1) / kRounds;
      StreamScratch& sc = scratch.local();
      for (; pc.next < stop; pc.next = std::min(stop, pc.next + kStepChunks)) {
        if (CancellationRequested()) return;
        StreamStep(p, v, off, scale, pc.next, std::min(stop, pc.next + kStepChunks), &pc, &sc);
      }
    });
    if (CancellationRequested()) return false;
    if (progress) progress(0.1 + 0.9 * static_cast<double>(round + 1) / kRounds);
  }
  std::vector<AllanExactSum> sums(p.na * p.nt);
  for (const StreamPiece& pc : pieces)
    for (size_t j = 0; j < sums.size(); ++j) sums[j].Add(pc.sums[j]);
  out->resize(sums.size());
  for (size_t j = 0; j < sums.size(); ++j) (*out)[j] = sums[j].Value();
  return true;
}

}  // namespace covprop::allan_detail
