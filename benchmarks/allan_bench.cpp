/// \file
/// Overlapping Allan variance of recorded data (docs/allan.md#data): 3 axes of raw float32
/// samples, octave grid, against one sequential read of the same file in the same run (the
/// baseline; the goal is at most 4x it). The file has COVPROP_ALLAN_BENCH_SAMPLES rows (default
/// 1e8, 1.2 GB; use 1e6 to 1e7 for a quick run) and is written once to the temporary directory
/// (COVPROP_ALLAN_BENCH_DIR overrides it) and removed at exit. Cached runs see the file in the
/// page cache; cold runs (cold:1) evict the file from it before the read and before the Allan
/// variance, so each reads the file from the disk once. engine:0 the phase array, engine:1 the
/// streaming engine (docs/allan.md#data).

#include <benchmark/benchmark.h>

#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "covprop/analysis/allan_data.hpp"

namespace covprop::bench {
namespace {

long long AllanSamples() {
  const char* s = std::getenv("COVPROP_ALLAN_BENCH_SAMPLES");
  const long long n = s ? std::atoll(s) : 100000000LL;
  return n > 1000 ? n : 1000;
}

// The 3-axis file: white noise plus a slow random walk per axis (float32, little endian).
class AllanFile {
 public:
  AllanFile() {
    const char* dir = std::getenv("COVPROP_ALLAN_BENCH_DIR");
    path_ = (dir ? std::filesystem::path(dir) : std::filesystem::temp_directory_path()) /
            ("covprop_allan_bench_" + std::to_string(AllanSamples()) + ".f32");
    rows_ = AllanSamples();
    std::ofstream out(path_, std::ios::binary);
    std::mt19937_64 gen(20);
    std::normal_distribution<float> nd;
    std::vector<float> buf;
    buf.reserve(3 << 16);
    float walk[3] = {0, 0, 0};
    for (long long k = 0; k < rows_; ++k) {
      for (int a = 0; a < 3; ++a) {
        walk[a] += 1e-3f * nd(gen);
        buf.push_back(nd(gen) + walk[a]);
      }
      if (buf.size() >= (3u << 16) || k + 1 == rows_) {
        out.write(reinterpret_cast<const char*>(buf.data()),
                  static_cast<std::streamsize>(buf.size() * sizeof(float)));
        buf.clear();
      }
    }
  }
  ~AllanFile() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
  const std::string path() const { return path_.string(); }
  long long rows() const { return rows_; }

 private:
  std::filesystem::path path_;
  long long rows_ = 0;
};

const AllanFile& File() {
  static const AllanFile file;
  return file;
}

// Baseline: one sequential read of the whole file in 4 MiB blocks; seconds.
double SequentialRead(const std::string& path) {
  std::vector<char> buf(4 << 20);
  const auto t0 = std::chrono::steady_clock::now();
  std::FILE* fp = std::fopen(path.c_str(), "rb");
  if (!fp) return -1.0;
  size_t got;
  unsigned char x = 0;
  while ((got = std::fread(buf.data(), 1, buf.size(), fp)) > 0)
    x ^= static_cast<unsigned char>(buf[got - 1]);
  std::fclose(fp);
  benchmark::DoNotOptimize(x);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Evicts the file's pages from the page cache (posix_fadvise DONTNEED: no root needed, no other
// file touched); false where that fails.
bool EvictFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return false;
  const bool ok = ::posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED) == 0;
  ::close(fd);
  return ok;
}

// The overlapping Allan variance of the 3 axes on the octave grid (memory-mapped reader),
// each iteration against one sequential read of the same file just before it: counters
// read_ms, allan_ms and ratio (of the last iteration). Arg 0: threads (0 = all); arg 1: 1 =
// cold, the file evicted from the page cache before the read and again before the Allan
// variance; arg 2: the engine (0 phase array, 1 streaming).
void BM_AllanOverlapping3Axes(benchmark::State& state) {
  const AllanFile& f = File();
  AllanDataOptions o;
  o.rate = 100.0;
  o.num_threads = static_cast<int>(state.range(0));
  const bool cold = state.range(1) != 0;
  o.engine = state.range(2) != 0 ? AllanEngine::kStreaming : AllanEngine::kPhaseArray;
  size_t points = 0;
  double read = 0.0, allan = 0.0;
  for (auto _ : state) {
    if (cold && !EvictFile(f.path())) {
      state.SkipWithError("cold run: cannot evict the file from the page cache");
      return;
    }
    read = SequentialRead(f.path());
    if (read < 0.0) {
      state.SkipWithError("cannot open the benchmark file");
      return;
    }
    if (cold) EvictFile(f.path());
    const auto t0 = std::chrono::steady_clock::now();
    const AllanDataSummary s = OverlappingAllanVariance(*OpenAllanRawFloat32(f.path(), 3), o);
    allan = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    points = s.tau.size();
    benchmark::DoNotOptimize(s.avar.data());
    state.SetIterationTime(allan);
  }
  state.counters["rows"] = static_cast<double>(f.rows());
  state.counters["taus"] = static_cast<double>(points);
  state.counters["read_ms"] = 1e3 * read;
  state.counters["allan_ms"] = 1e3 * allan;
  state.counters["ratio"] = allan / read;
  state.SetBytesProcessed(state.iterations() * f.rows() * 3 * 4);
}

BENCHMARK(BM_AllanOverlapping3Axes)
    ->ArgsProduct({{1, 0}, {0, 1}, {0, 1}})
    ->ArgNames({"threads", "cold", "engine"})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime();

}  // namespace
}  // namespace covprop::bench
