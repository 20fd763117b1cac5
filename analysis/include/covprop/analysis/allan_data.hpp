#pragma once
/// \file
/// The overlapping Allan variance of recorded sensor data (`docs/allan.md#data`): rate samples
/// y_k or increment samples (y integrated over each sample) at a known sample rate, up to 6
/// axes, read block by block from a CSV file, a raw little-endian float32 file (memory
/// mapped) or a matrix. Per axis the phase \f$\theta_k\f$ (cumulative sum, built in blocks: a
/// double sum inside each block of 4096 samples on a long double running base, so rounding does
/// not grow with N) is either held as one array of doubles or, for a mapped file by default,
/// rebuilt window by window from the mapping with the same bits (memory independent of N,
/// AllanEngine); each tau = m tau0 costs O(N), all tau of a chunk of k at once:
/// \f[ \sigma^2(\tau) = \frac{1}{2\tau^2 (N_\theta - 2m)} \sum_{k=0}^{N_\theta - 2m - 1}
///     (\theta_{k+2m} - 2\theta_{k+m} + \theta_k)^2, \quad N_\theta = N + 1. \f]
/// Confidence intervals: chi-square with the equivalent degrees of freedom of Howe, Allan and
/// Barnes (1981) for the noise type read from the local slope of the curve.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"

namespace covprop {

/// What a sample is: the rate itself, or the rate integrated over the sample (an angle or
/// velocity increment).
enum class AllanSampleKind { kRate, kIncrement };
const char* ToString(AllanSampleKind kind);  ///< "rate", "increment"
bool FromString(const std::string& text, AllanSampleKind* kind);

/// Samples readable in place (the mapped raw float32 file): sample (row r, axis a) is
/// `data[r * stride + offset[a]]`, native float32.
struct AllanMappedSamples {
  const float* data = nullptr;
  size_t rows = 0;
  size_t stride = 0;
  std::vector<size_t> offset;
};

/// Sample columns read block by block. Read() fills up to max_rows rows of num_axes() values
/// (row-major) and returns the rows read, 0 at the end; InputError for malformed data.
class AllanDataSource {
 public:
  virtual ~AllanDataSource() = default;
  /// True, with *view filled, when the samples can be read in place (random access, no copy);
  /// then OverlappingAllanVariance() builds the phase in parallel from the mapping.
  virtual bool Mapped(AllanMappedSamples* view) const {
    (void)view;
    return false;
  }
  virtual int num_axes() const = 0;
  virtual std::vector<std::string> axis_names() const = 0;
  /// Rows expected in all (exact for raw and matrix sources, an estimate for CSV), -1 unknown.
  virtual long long size_hint() const = 0;
  virtual size_t Read(double* out, size_t max_rows) = 0;
};

/// A CSV file (comma, semicolon, tab or blank separated; an optional header line of names;
/// lines starting with '#' skipped). `columns`: 0-based indices or header names of the axes
/// (1 to 6); empty = every column but the first (the time), or the only column.
std::unique_ptr<AllanDataSource> OpenAllanCsv(const std::string& path,
                                              const std::vector<std::string>& columns = {});
/// A raw little-endian float32 file of `num_columns` values per row (memory mapped); `columns`
/// as for CSV (indices only), empty = all but the first when num_columns > 1.
std::unique_ptr<AllanDataSource> OpenAllanRawFloat32(const std::string& path, int num_columns,
                                                     const std::vector<std::string>& columns = {});
/// Rows of `samples` (N x axes, copied).
std::unique_ptr<AllanDataSource> AllanMatrixSource(const Matrix& samples,
                                                   std::vector<std::string> names = {});

/// How OverlappingAllanVariance() works through a mapped source (`docs/allan.md#data`); both
/// give the same bits. Streams (CSV, matrix) always use the phase array.
enum class AllanEngine {
  /// The phase of each axis as one array of N + 1 doubles (8 (N + 1) bytes per axis).
  kPhaseArray,
  /// The phase rebuilt window by window from the mapping: memory independent of N.
  kStreaming,
};
const char* ToString(AllanEngine engine);  ///< "phase-array", "streaming"
bool FromString(const std::string& text, AllanEngine* engine);

/// Options of OverlappingAllanVariance(); defaults are what `covprop allan DATA` uses.
struct AllanDataOptions {
  double rate = 0.0;                         ///< sample rate [Hz], finite > 0 (required)
  AllanSampleKind kind = AllanSampleKind::kRate;
  /// Averaging times [s]; each becomes m = round(tau rate) >= 1 (duplicates dropped, m <= N/2).
  /// Empty: the octave grid m = 1, 2, 4, ... (points_per_octave > 1: denser, log spaced).
  std::vector<double> tau;
  int points_per_octave = 1;                 ///< in [1, 64], for the default grid
  /// Largest m of the default grid as a fraction of N, in (0, 0.5].
  double max_fraction = 0.25;
  double confidence = 0.683;                 ///< two-sided level of the bounds, in (0, 1)
  int num_threads = 0;                       ///< threads (results are bitwise independent of it)
  AllanEngine engine = AllanEngine::kStreaming;  ///< for a mapped source
  /// Called now and then with the fraction of the work done, in [0, 1].
  std::function<void(double)> progress;
  bool IsValid(std::string* error) const;
};

/// Result of OverlappingAllanVariance(). Per axis a, per averaging time i.
struct AllanDataSummary {
  Status status = Status::kSuccess;          ///< kSuccess or kCancelled
  std::string message;
  std::string method = "overlapping";
  double seconds = 0.0;
  std::vector<std::string> warnings;
  long long samples = 0;                     ///< N per axis
  double sample_period = 0.0;                ///< tau0 = 1 / rate [s]
  std::vector<std::string> axis_names;
  std::vector<long long> m;                  ///< averaging factors
  std::vector<double> tau;                   ///< m tau0 [s]
  std::vector<std::vector<double>> avar;     ///< [a][i], unit^2
  std::vector<std::vector<double>> lower, upper;  ///< [a][i] chi-square bounds on avar
  std::vector<std::vector<double>> edf;      ///< [a][i] equivalent degrees of freedom
  std::vector<std::vector<int>> alpha;       ///< [a][i] noise exponent used (S_y ~ f^alpha)
};

/// Reads the source once and computes the overlapping Allan variance of every axis.
/// InputError: invalid options, fewer than 4 samples, a non-finite sample, malformed data.
AllanDataSummary OverlappingAllanVariance(AllanDataSource& source, const AllanDataOptions& options);

/// Equivalent degrees of freedom of the overlapping Allan variance at averaging factor m of
/// n_phase phase points for power-law noise S_y ~ f^alpha, alpha in {2, 1, 0, -1, -2}
/// (Howe, Allan, Barnes 1981; `docs/allan.md#confidence-intervals`). InputError otherwise.
double AllanEdf(int alpha, long long n_phase, long long m);
/// Noise exponent alpha for a local log-log slope mu of the Allan variance (alpha = -mu - 1,
/// rounded into {2, 0, -1, -2}; slopes below -1.5 read as white phase noise, alpha = 2).
/// OverlappingAllanVariance() accepts alpha = 2 only where the slope is resolved (its standard
/// error at most kResolvedSlope); elsewhere it keeps the previous tau's type.
int AllanAlphaFromSlope(double mu);
/// Standard error of the log-log slope between factors m_lo < m_hi of n_phase phase points:
/// sqrt(2/nu_lo + 2/nu_hi) / ln(m_hi / m_lo), nu the white-rate EDF (the two estimates taken
/// as independent, which overstates it). InputError unless 1 <= m_lo < m_hi, N >= 2 m_hi + 1.
double AllanSlopeStandardError(long long n_phase, long long m_lo, long long m_hi);
/// Largest slope standard error at which a white-phase reading is accepted: half the distance
/// from white rate (slope -1) to the white-phase threshold (-1.5).
inline constexpr double kResolvedSlope = 0.25;
/// The two-sided chi-square interval [lower, upper] at `confidence` for an Allan variance
/// estimate with `edf` degrees of freedom.
void AllanInterval(double avar, double edf, double confidence, double* lower, double* upper);

}  // namespace covprop
