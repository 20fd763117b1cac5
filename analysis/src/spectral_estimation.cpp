#include "covprop/analysis/spectral_estimation.hpp"
#include "covprop/core/error.hpp"

#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include <unsupported/Eigen/FFT>

namespace covprop {
namespace {

constexpr double kPi = 3.14159265358979323846;

void RequireFiniteSamples(const Vector& x) {
  for (Eigen::Index i = 0; i < x.size(); ++i)
    if (!std::isfinite(x(i)))
      throw InputError("sample " + std::to_string(i) + " is not finite");
}

}  // namespace

bool WelchOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (segment_length < 8)
    return fail("segment_length must be >= 8, got " + std::to_string(segment_length));
  if (!(overlap >= 0 && overlap < 1)) return fail("overlap must be in [0, 1)");
  return true;
}

WelchEstimate WelchPsd(const Vector& x, double dt, const WelchOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("WelchOptions: " + why);
  if (!std::isfinite(dt) || dt <= 0) throw InputError("dt must be finite and > 0");
  const int L = options.segment_length;
  if (x.size() < L)
    throw InputError("need at least one segment of " + std::to_string(L) +
                                " samples, have " + std::to_string(x.size()));
  RequireFiniteSamples(x);
  const int shift = std::max(1, static_cast<int>(std::lround(L * (1.0 - options.overlap))));
  // Periodic Hann window: w_n = sin^2(pi n / L) (exact overlap-add at 50%).
  Vector w(L);
  for (int i = 0; i < L; ++i) w(i) = std::pow(std::sin(kPi * i / L), 2);
  const double w2 = w.squaredNorm();

  Eigen::FFT<double> fft;
  std::vector<double> segment(static_cast<size_t>(L));
  std::vector<std::complex<double>> spectrum;
  const int bins = L / 2 + 1;
  WelchEstimate result;
  result.psd = Vector::Zero(bins);
  int K = 0;
  for (Eigen::Index start = 0; start + L <= x.size(); start += shift, ++K) {
    const double mean = options.detrend_mean ? x.segment(start, L).mean() : 0.0;
    for (int i = 0; i < L; ++i) segment[static_cast<size_t>(i)] = (x(start + i) - mean) * w(i);
    fft.fwd(spectrum, segment);
    for (int k = 0; k < bins; ++k) result.psd(k) += std::norm(spectrum[static_cast<size_t>(k)]);
  }
  // Two-sided PSD per rad/s: dt |X|^2 / sum w^2 (white noise of variance s^2 gives dt s^2).
  result.psd *= dt / (w2 * K);
  result.segments = K;
  result.omega.resize(bins);
  for (int k = 0; k < bins; ++k) result.omega(k) = 2 * kPi * k / (L * dt);
  // Equivalent dof (Welch 1967): correlation of the squared window overlaps.
  double denom = 1.0;
  for (int m = 1; m < K && m * shift < L; ++m) {
    double c = 0;
    for (int i = 0; i + m * shift < L; ++i) c += w(i) * w(i + m * shift);
    const double rho = c * c / (w2 * w2);
    denom += 2.0 * (1.0 - static_cast<double>(m) / K) * rho;
  }
  result.dof = 2.0 * K / denom;
  return result;
}

Vector SampleAutocovariance(const Vector& x, int max_lag, bool subtract_mean) {
  const Eigen::Index n = x.size();
  if (max_lag < 0 || max_lag >= n)
    throw InputError("max_lag must be in [0, " + std::to_string(n - 1) + "], got " +
                                std::to_string(max_lag));
  RequireFiniteSamples(x);
  const double m = subtract_mean ? x.mean() : 0.0;
  const Vector y = x.array() - m;
  Vector r(max_lag + 1);
  for (int k = 0; k <= max_lag; ++k)
    r(k) = y.head(n - k).dot(y.tail(n - k)) / static_cast<double>(n);
  return r;
}

Vector BartlettVariance(const Vector& rho, long long n) {
  if (rho.size() == 0) throw InputError("rho must not be empty");
  if (n < 1) throw InputError("n must be >= 1");
  const long long M = rho.size();
  // rho at any integer lag (even, zero beyond the given ones).
  auto at = [&](long long k) { k = k < 0 ? -k : k; return k < M ? rho(k) : 0.0; };
  Vector var = Vector::Zero(M);
  for (long long k = 1; k < M; ++k) {
    double s = 0;
    for (long long m = -(M + k); m <= M + k; ++m) {
      const double rm = at(m);
      s += at(m + k) * at(m - k) + rm * rm - 4 * at(k) * rm * at(m - k) +
           2 * at(k) * at(k) * rm * rm;
    }
    var(k) = s / static_cast<double>(n);
  }
  return var;
}

}  // namespace covprop
