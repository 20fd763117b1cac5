// Empirical overlapping Allan variance: a hand-computed case, rate vs increment samples, the
// readers (CSV, raw float32), EDF formulas at known limits, the estimate against the theory of
// simulated processes (the 48-state tactical gyroscope by Monte Carlo), bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "covprop/analysis/allan_data.hpp"
#include "covprop/analysis/allan_theory.hpp"
#include "covprop/analysis/monte_carlo.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/models/shaping_filters.hpp"
#include "test_allan_support.hpp"

namespace covprop {
namespace {

// Brute-force overlapping AVAR straight from the definition (rate samples).
double Direct(const std::vector<double>& y, double tau0, int m) {
  const int n = static_cast<int>(y.size());
  double s = 0.0;
  int count = 0;
  for (int k = 0; k + 2 * m <= n; ++k) {
    double a = 0.0, b = 0.0;
    for (int j = 0; j < m; ++j) {
      a += y[k + j];
      b += y[k + m + j];
    }
    const double d = (b - a) / m;
    s += d * d;
    ++count;
  }
  return s / (2.0 * count);
  (void)tau0;
}

TEST(AllanData, MatchesTheDefinition) {
  std::mt19937_64 gen(3);
  std::normal_distribution<double> nd;
  std::vector<double> y(301);
  Matrix M(301, 1);
  for (size_t i = 0; i < y.size(); ++i) M(i, 0) = y[i] = 5.0 + nd(gen) + 0.01 * i;
  AllanDataOptions o;
  o.rate = 10.0;
  o.tau = {0.1, 0.3, 0.7, 1.5, 15.0};
  auto src = AllanMatrixSource(M);
  const AllanDataSummary s = OverlappingAllanVariance(*src, o);
  ASSERT_EQ(s.status, Status::kSuccess);
  ASSERT_EQ(s.m, (std::vector<long long>{1, 3, 7, 15, 150}));
  for (size_t i = 0; i < s.m.size(); ++i)
    EXPECT_NEAR(s.avar[0][i], Direct(y, 0.1, static_cast<int>(s.m[i])), 1e-12 * s.avar[0][i]);
  EXPECT_EQ(s.samples, 301);
}

TEST(AllanData, IncrementSamplesGiveTheSameCurveAsRates) {
  std::mt19937_64 gen(5);
  std::normal_distribution<double> nd;
  Matrix rate(1000, 2), inc(1000, 2);
  for (int i = 0; i < 1000; ++i)
    for (int a = 0; a < 2; ++a) {
      rate(i, a) = nd(gen) * (a + 1);
      inc(i, a) = rate(i, a) * 0.01;
    }
  AllanDataOptions o;
  o.rate = 100.0;
  const AllanDataSummary r = OverlappingAllanVariance(*AllanMatrixSource(rate), o);
  o.kind = AllanSampleKind::kIncrement;
  const AllanDataSummary d = OverlappingAllanVariance(*AllanMatrixSource(inc), o);
  ASSERT_EQ(r.m, d.m);
  EXPECT_EQ(r.m, (std::vector<long long>{1, 2, 4, 8, 16, 32, 64, 128}));  // up to N/4
  for (int a = 0; a < 2; ++a)
    for (size_t i = 0; i < r.m.size(); ++i) {
      EXPECT_NEAR(r.avar[a][i], d.avar[a][i], 1e-10 * r.avar[a][i]);
      EXPECT_LT(r.lower[a][i], r.avar[a][i]);
      EXPECT_GT(r.upper[a][i], r.avar[a][i]);
    }
}

TEST(AllanData, CsvAndRawReadersAgreeWithTheMatrix) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("covprop_allan_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::mt19937_64 gen(9);
  std::normal_distribution<double> nd;
  const int n = 2000;
  Matrix M(n, 2);
  std::ofstream csv(dir / "d.csv");
  csv << "# a comment\ntime,gx,gy\n";
  std::vector<float> raw;
  for (int i = 0; i < n; ++i) {
    const float t = 0.01f * i, a = static_cast<float>(nd(gen)), b = static_cast<float>(nd(gen));
    M(i, 0) = a;
    M(i, 1) = b;
    char line[128];
    std::snprintf(line, sizeof line, "%.9g,%.9g,%.9g\n", t, a, b);
    csv << line;
    raw.insert(raw.end(), {t, a, b});
  }
  csv.close();
  std::ofstream(dir / "d.f32", std::ios::binary)
      .write(reinterpret_cast<const char*>(raw.data()), raw.size() * 4);
  AllanDataOptions o;
  o.rate = 100.0;
  const AllanDataSummary m = OverlappingAllanVariance(*AllanMatrixSource(M), o);
  const AllanDataSummary c = OverlappingAllanVariance(*OpenAllanCsv((dir / "d.csv").string()), o);
  const AllanDataSummary r =
      OverlappingAllanVariance(*OpenAllanRawFloat32((dir / "d.f32").string(), 3), o);
  const AllanDataSummary y = OverlappingAllanVariance(*OpenAllanCsv((dir / "d.csv").string(), {"gy"}), o);
  EXPECT_EQ(c.axis_names, (std::vector<std::string>{"gx", "gy"}));
  for (int a = 0; a < 2; ++a)
    for (size_t i = 0; i < m.m.size(); ++i) {
      // The CSV holds the floats to 9 digits: samples differ by ~1e-9 relative.
      EXPECT_NEAR(c.avar[a][i], m.avar[a][i], 1e-7 * m.avar[a][i]);
      EXPECT_NEAR(r.avar[a][i], m.avar[a][i], 1e-12 * m.avar[a][i]);
    }
  for (size_t i = 0; i < m.m.size(); ++i) EXPECT_NEAR(y.avar[0][i], m.avar[1][i], 1e-7 * m.avar[1][i]);
  // Malformed input.
  std::ofstream(dir / "bad.csv") << "1,2\n3,x\n";
  EXPECT_THROW(OverlappingAllanVariance(*OpenAllanCsv((dir / "bad.csv").string()), o), InputError);
  std::ofstream(dir / "odd.f32", std::ios::binary) << "abcde";
  EXPECT_THROW(OpenAllanRawFloat32((dir / "odd.f32").string(), 1), InputError);
  EXPECT_THROW(OpenAllanCsv((dir / "d.csv").string(), {"nope"}), InputError);
  EXPECT_THROW(OpenAllanCsv((dir / "missing.csv").string()), InputError);
  fs::remove_all(dir);
}

// Long double reference straight from the definition: the phase summed in long double (64-bit
// mantissa) and the second differences in long double.
std::vector<long double> ReferenceAvar(const std::vector<float>& y, double tau0,
                                       const std::vector<long long>& ms) {
  std::vector<long double> th(y.size() + 1, 0.0L), out;
  for (size_t k = 0; k < y.size(); ++k) th[k + 1] = th[k] + static_cast<long double>(y[k]) * tau0;
  for (long long m : ms) {
    long double s = 0.0L;
    const size_t terms = th.size() - 2 * m;
    for (size_t k = 0; k < terms; ++k) {
      const long double d = th[k + 2 * m] - 2.0L * th[k + m] + th[k];
      s += d * d;
    }
    out.push_back(s / (2.0L * terms * (m * tau0) * (m * tau0)));
  }
  return out;
}

TEST(AllanData, BlockedPhaseAgainstALongDoubleReference) {
  // 2^20 + 777 rate samples with a large bias (1e3), a rate random walk (so removing the first
  // samples' mean does not keep the phase small) and white noise. Measured: the blocked phase is
  // within 1.3e-13 (at m = 1, 4e-14 above); a plain double running sum of the samples is off by
  // 1e-10 at m = 1 and 3e-11 at m ~ 4096. Averaging factors straddle the 4096-sample blocks
  // and 8192-term chunks of the kernel.
  std::mt19937_64 gen(17);
  std::normal_distribution<double> nd;
  const size_t n = (1u << 20) + 777;
  std::vector<float> y(n);
  double walk = 0.0;
  for (size_t k = 0; k < n; ++k) {
    walk += 1e-2 * nd(gen);
    y[k] = static_cast<float>(1e3 + walk + nd(gen));
  }
  const double rate = 100.0;
  AllanDataOptions o;
  o.rate = rate;
  for (double m : {1.0, 3.0, 4095.0, 4096.0, 4097.0, 8191.0, 8193.0, 12345.0, 65536.0, 200001.0,
                   static_cast<double>(n / 2)})
    o.tau.push_back(m / rate);
  Matrix M(static_cast<Eigen::Index>(n), 1);
  for (size_t k = 0; k < n; ++k) M(static_cast<Eigen::Index>(k), 0) = y[k];
  const AllanDataSummary s = OverlappingAllanVariance(*AllanMatrixSource(M), o);
  const std::vector<long double> ref = ReferenceAvar(y, 1.0 / rate, s.m);
  ASSERT_EQ(s.m.size(), 11u);
  for (size_t i = 0; i < s.m.size(); ++i)
    EXPECT_NEAR(s.avar[0][i] / static_cast<double>(ref[i]), 1.0, 1e-12) << "m " << s.m[i];
}

TEST(AllanData, BitsDoNotDependOnThreadsOrOnTheReader) {
  // The mapped raw file (parallel phase over blocks) and the same floats as a matrix (the block
  // stream) give the same bits, for 1, 2 and all threads; 3 axes, dense grid, N not a multiple
  // of the blocks.
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("covprop_allan_bits_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::mt19937_64 gen(23);
  std::normal_distribution<float> nd;
  const int n = 150001;
  std::vector<float> raw(3 * static_cast<size_t>(n));
  Matrix M(n, 3);
  float walk = 0.0f;
  for (int i = 0; i < n; ++i) {
    walk += 0.01f * nd(gen);
    for (int a = 0; a < 3; ++a) M(i, a) = raw[3 * i + a] = nd(gen) * (a + 1) + (a == 2 ? walk : 0.0f);
  }
  std::ofstream(dir / "d.f32", std::ios::binary)
      .write(reinterpret_cast<const char*>(raw.data()), static_cast<std::streamsize>(raw.size() * 4));
  AllanDataOptions o;
  o.rate = 50.0;
  o.points_per_octave = 3;
  o.num_threads = 1;
  const AllanDataSummary ref = OverlappingAllanVariance(*AllanMatrixSource(M), o);
  ASSERT_GT(ref.m.size(), 40u);
  for (int threads : {1, 2, 0}) {
    o.num_threads = threads;
    const AllanDataSummary mat = OverlappingAllanVariance(*AllanMatrixSource(M), o);
    const AllanDataSummary map =
        OverlappingAllanVariance(*OpenAllanRawFloat32((dir / "d.f32").string(), 3, {"0", "1", "2"}), o);
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(mat.avar[a], ref.avar[a]) << threads;
      EXPECT_EQ(map.avar[a], ref.avar[a]) << threads;
    }
  }
  fs::remove_all(dir);
}

// Writes `raw` (rows x columns float32) to `path`.
void WriteRaw(const std::filesystem::path& path, const std::vector<float>& raw) {
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(raw.data()), static_cast<std::streamsize>(raw.size() * 4));
}

TEST(AllanData, StreamingEngineEqualsThePhaseArray) {
  // The streaming engine rebuilds the phase window by window (regions of offsets 0, m, 2m, each
  // cursor starting from its own block base, pieces of the terms in parallel): it must give the
  // phase array's bits. Record lengths around the 4096-sample blocks and 8192-term chunks, a
  // record whose factors reach offsets beyond the 32768-term regions (N = 2^18 + 3), explicit
  // factors up to N / 2, 1 to 3 of 4 raw columns, 1, 2 and all threads.
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("covprop_allan_engine_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::mt19937_64 gen(29);
  std::normal_distribution<float> nd;
  for (size_t n : {4ul, 5ul, 4095ul, 4096ul, 4097ul, 8193ul, 32769ul, 262147ul}) {
    std::vector<float> raw(4 * n);
    float walk = 0.0f;
    for (size_t k = 0; k < n; ++k) {
      walk += 0.01f * nd(gen);
      for (int c = 0; c < 4; ++c) raw[4 * k + c] = 3.0f + nd(gen) * (c + 1) + (c == 3 ? walk : 0.0f);
    }
    const fs::path file = dir / ("d" + std::to_string(n) + ".f32");
    WriteRaw(file, raw);
    for (int grid = 0; grid < 3; ++grid) {
      AllanDataOptions o;
      o.rate = 10.0;
      if (grid == 1) o.points_per_octave = 3;
      if (grid == 2)
        for (double m : {1.0, 7.0, 4096.0, 40000.0, 65537.0, std::floor(n / 3.0), std::floor(n / 2.0)})
          o.tau.push_back(m / o.rate);
      std::vector<std::vector<std::string>> col_sets = {{"0", "2", "3"}};
      if (n < 100000) col_sets.insert(col_sets.end(), {{"1"}, {"1", "3"}});  // (keeps it fast)
      for (const std::vector<std::string>& cols : col_sets) {
        o.engine = AllanEngine::kPhaseArray;
        o.num_threads = 1;
        const AllanDataSummary ref = OverlappingAllanVariance(*OpenAllanRawFloat32(file.string(), 4, cols), o);
        ASSERT_FALSE(ref.m.empty());
        o.engine = AllanEngine::kStreaming;
        for (int threads : {1, 2, 0}) {
          o.num_threads = threads;
          const AllanDataSummary s = OverlappingAllanVariance(*OpenAllanRawFloat32(file.string(), 4, cols), o);
          ASSERT_EQ(s.m, ref.m);
          for (size_t a = 0; a < cols.size(); ++a)
            EXPECT_EQ(s.avar[a], ref.avar[a]) << "n " << n << " grid " << grid << " threads " << threads;
        }
      }
    }
  }
  // A non-finite sample: the same error from both engines (the first one of the first axis).
  std::vector<float> raw(2 * 10000, 1.0f);
  raw[2 * 7000 + 1] = NAN;
  raw[2 * 9000 + 0] = INFINITY;
  WriteRaw(dir / "bad.f32", raw);
  for (AllanEngine e : {AllanEngine::kPhaseArray, AllanEngine::kStreaming}) {
    AllanDataOptions o;
    o.rate = 1.0;
    o.engine = e;
    try {
      OverlappingAllanVariance(*OpenAllanRawFloat32((dir / "bad.f32").string(), 2, {"0", "1"}), o);
      ADD_FAILURE() << "no error from " << ToString(e);
    } catch (const InputError& err) {
      EXPECT_EQ(std::string(err.what()), "Allan data: sample 9001 of axis col0 is not finite");
    }
  }
  AllanEngine e;
  EXPECT_TRUE(FromString("phase-array", &e) && e == AllanEngine::kPhaseArray);
  EXPECT_TRUE(FromString(ToString(AllanEngine::kStreaming), &e) && e == AllanEngine::kStreaming);
  EXPECT_FALSE(FromString("fast", &e));
  fs::remove_all(dir);
}

// Portable normal deviates (splitmix64 and Box–Muller), so that a chosen seed gives the same
// data with every standard library.
struct PortableNormal {
  std::uint64_t state;
  double Uniform() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 0.5) * 0x1p-53;
  }
  double operator()() {
    const double u = Uniform(), v = Uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * v);
  }
};

TEST(AllanData, AChanceDipAtTheLargestTauIsNotReadAsWhitePhase) {
  // White rate noise and a rate random walk, 2^16 samples: seed 7 dips at the largest tau
  // (m = N/4, about 4 dof), a local slope of -2.3, which reads as white phase noise and gave
  // that row's EDF, ~N/3 = 21846 (the old behaviour). The slope's standard error there is 1.2,
  // so the previous tau's type (white rate) is kept, with its EDF (4).
  const int n = 1 << 16;
  PortableNormal g{7};
  Matrix M(n, 1);
  double walk = 0.0;
  for (int k = 0; k < n; ++k) {
    walk += 1e-3 * g();
    M(k, 0) = g() + walk;
  }
  AllanDataOptions o;
  o.rate = 100.0;
  const AllanDataSummary s = OverlappingAllanVariance(*AllanMatrixSource(M), o);
  const size_t last = s.m.size() - 1;
  ASSERT_EQ(s.m[last], n / 4);
  const double mu = std::log(s.avar[0][last] / s.avar[0][last - 1]) / std::log(2.0);
  ASSERT_EQ(AllanAlphaFromSlope(mu), 2) << mu;  // the dip is there
  EXPECT_GT(AllanSlopeStandardError(n + 1, s.m[last - 1], s.m[last]), kResolvedSlope);
  EXPECT_EQ(s.alpha[0][last], 0);
  EXPECT_NEAR(s.edf[0][last], AllanEdf(0, n + 1, n / 4), 1e-12);
  EXPECT_LT(s.edf[0][last], 10.0);
  for (size_t i = 0; i < s.m.size(); ++i) EXPECT_NE(s.alpha[0][i], 2) << s.m[i];
  // Genuine white phase noise (rates = differences of white phase) keeps alpha = 2 everywhere,
  // the unresolved largest tau included (it inherits the resolved type below it).
  PortableNormal h{8};
  double x0 = h();
  for (int k = 0; k < n; ++k) {
    const double x1 = h();
    M(k, 0) = x1 - x0;
    x0 = x1;
  }
  const AllanDataSummary q = OverlappingAllanVariance(*AllanMatrixSource(M), o);
  for (size_t i = 0; i < q.m.size(); ++i) EXPECT_EQ(q.alpha[0][i], 2) << q.m[i];
  // By hand: nu(m = 1) = (3 (N - 1) / 2 - 2 (N - 2) / N) 4/9 = 43689.1, nu(2) = 37448.3,
  // sqrt(2/43689.1 + 2/37448.3) / ln 2 = 0.0143681.
  EXPECT_NEAR(AllanSlopeStandardError(n + 1, 1, 2), 0.0143681, 1e-6);
  EXPECT_THROW(AllanSlopeStandardError(n + 1, 2, 2), InputError);
  EXPECT_THROW(AllanSlopeStandardError(10, 2, 5), InputError);
}

TEST(AllanData, EdfLimits) {
  // m = 1 white rate noise: the N_theta - 2 second differences have lag-1 correlation -1/2,
  // so edf ~ 2 N / 3; random walk of rate: white first differences, edf ~ N.
  EXPECT_NEAR(AllanEdf(0, 1000001, 1) / (2.0e6 / 3.0), 1.0, 1e-5);
  EXPECT_NEAR(AllanEdf(-2, 1000001, 1) / 1e6, 1.0, 1e-5);
  EXPECT_NEAR(AllanEdf(-1, 1000001, 1000) / (5e6 / 4000.0), 1.0, 1e-2);
  EXPECT_NEAR(AllanEdf(-1, 1000001, 1) / (2e6 / 2.3), 1.0, 1e-5);  // 2 (N-2)^2 / (2.3 N - 4.9)
  EXPECT_THROW(AllanEdf(3, 100, 1), InputError);
  EXPECT_THROW(AllanEdf(0, 10, 5), InputError);
  EXPECT_EQ(AllanAlphaFromSlope(-1.0), 0);
  EXPECT_EQ(AllanAlphaFromSlope(0.0), -1);
  EXPECT_EQ(AllanAlphaFromSlope(1.0), -2);
  EXPECT_EQ(AllanAlphaFromSlope(-2.0), 2);
  double lo, hi;
  AllanInterval(1.0, 10.0, 0.95, &lo, &hi);
  EXPECT_NEAR(lo, 10.0 / 20.4831774, 1e-6);
  EXPECT_NEAR(hi, 10.0 / 3.24697278, 1e-6);
}

// Exact EDF 2 E[A]^2 / Var A of the overlapping estimator A = mean of z_j^2 over the M = N - 2m
// Gaussian second differences z_j = sum_p c_p w_{j+p}: with R(k) = Cov(z_j, z_{j+k}),
// EDF = M^2 R(0)^2 / sum_{|k|<M} (M - |k|) R(k)^2. The w are unit white noise, or the increments
// of discrete flicker noise (Kasdin and Walter's (1 - z^-1)^(-1/2) filter of white noise: its
// increments (1 - z^-1)^(1/2) w have the autocovariance gamma(h) = -4 / (pi (4 h^2 - 1))), so
// that R(k) = sum_s a(s) gamma(k + s) with a the kernel's autocorrelation. Kernels: the rates
// themselves (white rate, or flicker phase when w are the phase increments): c = (-1 x m,
// +1 x m); the rates' increments (random walk of rate, or flicker rate when they are flicker
// increments): c_p = min(p, 2m - p), p = 0 .. 2m.
double ExactEdf(int alpha, long long n_phase, int m) {
  const bool rate_increments = alpha == -2 || alpha == -1, flicker = alpha == 1 || alpha == -1;
  std::vector<double> c;
  if (rate_increments)
    for (int p = 0; p <= 2 * m; ++p) c.push_back(std::min(p, 2 * m - p));
  else
    for (int p = 0; p < 2 * m; ++p) c.push_back(p < m ? -1.0 : 1.0);
  const long long L = static_cast<long long>(c.size()), M = n_phase - 2 * m;
  std::vector<double> a(L);
  for (long long s = 0; s < L; ++s)
    for (long long p = 0; p + s < L; ++p) a[s] += c[p] * c[p + s];
  auto gamma = [](long long h) { return -4.0 / (std::numbers::pi * (4.0 * static_cast<double>(h) * h - 1.0)); };
  double num = 0.0, den = 0.0;
  for (long long k = 0; k < M; ++k) {
    double r = 0.0;
    if (!flicker) {
      if (k >= L) break;  // R(k) = 0 beyond the kernel
      r = a[k];
    } else {
      for (long long s = -(L - 1); s <= L - 1; ++s) r += a[std::llabs(s)] * gamma(k + s);
    }
    if (k == 0) num = static_cast<double>(M) * M * r * r;
    den += (k == 0 ? 1.0 : 2.0) * static_cast<double>(M - k) * r * r;
  }
  return num / den;
}

TEST(AllanData, EdfAgainstTheExactGaussianValue) {
  // The NIST SP 1065 / Howe–Allan–Barnes approximations (docs/allan.md#confidence-intervals):
  // white rate noise within 2 % of the exact value; random walk of rate within 8 % for
  // N >= 10 m (the simple formula tends to N/m, the exact value to N/(1.079 m), Greenhall &
  // Riley's asymptote) and 11 % low at N = 5 m.
  for (long long n : {1001LL, 100001LL})
    for (int m : {1, 2, 4, 16, 64, 200}) {
      EXPECT_NEAR(AllanEdf(0, n, m) / ExactEdf(0, n, m), 1.0, 0.02) << n << " " << m;
      EXPECT_NEAR(AllanEdf(-2, n, m) / ExactEdf(-2, n, m), 1.0, 10 * m <= n ? 0.08 : 0.12)
          << n << " " << m;
    }
  EXPECT_NEAR(ExactEdf(-2, 1000001, 500) * 500 / 1e6, 1.0 / 1.079, 2e-3);
  EXPECT_NEAR(ExactEdf(0, 1000001, 500) * 500 / 1e6, 1.5, 2e-3);
}

TEST(AllanData, FlickerEdfAgainstTheExactGaussianValue) {
  // Flicker rate (bias instability, alpha = -1): the simple formula is 0 to 8 % above the exact
  // value for N >= 5 m (m = 1: 2 (N-2)^2 / (2.3 N - 4.9), 7 % high; large N / m: 5 N / (4 m)
  // against the exact N / (0.86 m)).
  for (long long n : {1001LL, 10001LL})
    for (int m : {1, 2, 4, 8, 16, 64, 200}) {
      if (n < 5 * m) continue;
      const double r = AllanEdf(-1, n, m) / ExactEdf(-1, n, m);
      EXPECT_GT(r, 0.94) << n << " " << m;
      EXPECT_LT(r, 1.08) << n << " " << m;
    }
  EXPECT_NEAR(ExactEdf(-1, 10001, 1) / 10000.0, 0.81, 0.01);
  // Flicker phase (alpha = +1, which the slope classifier never picks for rate data): within
  // 10 % for m <= 4 only; above, the formula overstates the EDF of Kasdin's discrete flicker
  // phase, 1.2x at N = 1e4, m = 8 and 1.8x at m = 200.
  for (int m : {1, 2, 4}) EXPECT_NEAR(AllanEdf(1, 10001, m) / ExactEdf(1, 10001, m), 1.0, 0.1) << m;
}

TEST(AllanData, BadOptionsAndTooFewSamples) {
  AllanDataOptions o;
  EXPECT_THROW(OverlappingAllanVariance(*AllanMatrixSource(Matrix::Ones(10, 1)), o), InputError);
  o.rate = 1.0;
  EXPECT_THROW(OverlappingAllanVariance(*AllanMatrixSource(Matrix::Ones(3, 1)), o), InputError);
  Matrix bad = Matrix::Ones(10, 1);
  bad(4, 0) = NAN;
  EXPECT_THROW(OverlappingAllanVariance(*AllanMatrixSource(bad), o), InputError);
  o.confidence = 1.0;
  EXPECT_THROW(OverlappingAllanVariance(*AllanMatrixSource(Matrix::Ones(10, 1)), o), InputError);
}

TEST(AllanData, TacticalGyroMonteCarloMatchesTheTheory) {
  // The 48-state tactical gyroscope (random constants, trends, ARW) with a Gauss–Markov drift.
  const LoadedModel lm = LoadModelString(R"(
name: gyro48
blocks:
  - name: gyro
    type: gyroscope
    grade: tactical
    drift: {process: gauss_markov, bias_instability_deg_per_h: 5.0, tau_s: 20}
)");
  const LinearModel& m = lm.model;
  ASSERT_EQ(m.num_states(), 48);
  const Eigen::Index out = 0;           // gyro.eps.x
  const Vector h = m.H.row(out).transpose();
  const double r = m.R(out, out);
  const double dt = 0.1;
  const long long steps = 4000;
  AllanDataOptions o;
  o.rate = 1.0 / dt;
  o.kind = AllanSampleKind::kIncrement;
  const int runs = 60;
  std::vector<std::vector<double>> est;
  AllanDataSummary last;
  for (int run = 0; run < runs; ++run) {
    const Matrix inc = PhaseIncrements(m, lm.P0, h, r, dt, steps, 11, run);
    last = OverlappingAllanVariance(*AllanMatrixSource(inc), o);
    est.push_back(last.avar[0]);
  }
  const AllanTheorySummary th = TheoreticalAllanVariance(m, lm.P0, h, r, last.tau);
  ASSERT_EQ(th.status, Status::kSuccess) << th.message;
  // Ensemble mean of the estimates vs the theory: within 3.5 standard errors at every tau.
  for (size_t i = 0; i < last.tau.size(); ++i) {
    double mean = 0.0, sq = 0.0;
    for (const auto& e : est) mean += e[i];
    mean /= runs;
    for (const auto& e : est) sq += (e[i] - mean) * (e[i] - mean);
    const double se = std::sqrt(sq / (runs - 1) / runs);
    EXPECT_NEAR(mean, th.avar[i], 3.5 * se) << "tau " << last.tau[i];
  }
}

}  // namespace
}  // namespace covprop
