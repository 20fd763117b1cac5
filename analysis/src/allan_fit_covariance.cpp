// Covariance of the relative errors of overlapping Allan variance estimates at several tau for
// a Gaussian process with the spectrum of an Allan model (docs/allan.md#fit): with
// K(w) = 16 sin^4(w tau/2) / w^2 the second difference's gain and T the record length,
//   Cov(A_a, A_b) = (2 / T) (1 / pi) int_0^W S(w)^2 K_a(w) K_b(w) dw / (4 tau_a^2 tau_b^2),
// W = pi / tau0 (Parseval on the cross-covariance of the two second-difference series).
#include <algorithm>
#include <cmath>
#include <vector>

#include "covprop/analysis/allan_fit.hpp"
#include "covprop/core/error.hpp"

namespace covprop {
namespace {

// Two-sided PSD (unit^2 s, w in rad/s) of the terms; the ramp (one random slope) has no
// spectrum to speak of here and is left out.
double TermsPsd(const std::vector<AllanTerm>& terms, double w, double tau0) {
  double s = 0.0;
  for (const AllanTerm& t : terms) switch (t.kind) {
      case AllanTerm::Kind::kWhite: s += t.value[0]; break;
      case AllanTerm::Kind::kRateRandomWalk: s += t.value[0] / (w * w); break;
      case AllanTerm::Kind::kQuantization: s += t.value[0] * t.value[0] * tau0 * w * w; break;
      case AllanTerm::Kind::kGaussMarkov: {
        const double sg = t.value[0], tc = t.value[1];
        s += 2.0 * sg * sg / tc / (w * w + 1.0 / (tc * tc));
        break;
      }
      case AllanTerm::Kind::kRamp: break;
    }
  return s;
}

// 8-point Gauss–Legendre on [a, b].
template <typename Fn>
double Gauss8(const Fn& f, double a, double b) {
  static const double x[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                              0.9602898564975363};
  static const double wt[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                               0.1012285362903763};
  const double c = 0.5 * (a + b), h = 0.5 * (b - a);
  double s = 0.0;
  for (int i = 0; i < 4; ++i) s += wt[i] * (f(c - h * x[i]) + f(c + h * x[i]));
  return h * s;
}

// int_0^W S^2 K_s K_l dw for tau_s <= tau_l: exact panels (a quarter period of the fastest
// factor still resolved) over the first kPeriods periods of each factor, beyond which a
// factor's sin^4 is replaced by its mean 3/8 (or the pair's joint mean when the taus are equal
// or in ratio 2, whose harmonics overlap).
double PairIntegral(const std::vector<AllanTerm>& terms, double ts, double tl, double tau0) {
  constexpr double kPeriods = 64.0;
  const double W = M_PI / tau0, ratio = tl / ts;
  const bool equal = std::abs(ratio - 1.0) < 1e-9, twice = std::abs(ratio - 2.0) < 1e-9;
  const bool tied = ratio < 3.0;
  auto psd2 = [&](double w) {
    const double s = TermsPsd(terms, w, tau0);
    return s * s;
  };
  auto sin4 = [](double x) {
    const double s = std::sin(x);
    return s * s * s * s;
  };
  auto exact = [&](double w) {
    return psd2(w) * 256.0 * sin4(0.5 * w * ts) * sin4(0.5 * w * tl) / (w * w * w * w);
  };
  auto half = [&](double w) {
    return psd2(w) * 256.0 * 0.375 * sin4(0.5 * w * ts) / (w * w * w * w);
  };
  const double mean = equal ? 35.0 / 128.0 : twice ? 7.0 / 64.0 : 9.0 / 64.0;
  auto tail = [&](double w) { return psd2(w) * 256.0 * mean / (w * w * w * w); };
  // Panels: geometric from w = 1e-6 / tl (below it the integrand is O(w^4)) to the period
  // scale, then uniform.
  auto integrate = [&](auto f, double a, double b, double width) {
    double s = 0.0;
    for (double w = a; w < b;) {
      const double step = std::min(width, 0.25 * w);
      const double e = std::min(b, w + step);
      s += Gauss8(f, w, e);
      w = e;
    }
    return s;
  };
  const double lo = 1e-6 / tl;
  const double w1 = std::min(W, 2.0 * M_PI * kPeriods / (tied ? ts : tl));
  double sum = integrate(exact, lo, w1, 0.5 * M_PI / tl);
  double w2 = w1;
  if (!tied && w1 < W) {
    w2 = std::min(W, 2.0 * M_PI * kPeriods / ts);
    sum += integrate(half, w1, w2, 0.5 * M_PI / ts);
  }
  if (w2 < W) {
    for (double w = w2; w < W;) {  // smooth: geometric panels
      const double e = std::min(W, 1.25 * w);
      sum += Gauss8(tail, w, e);
      w = e;
    }
  }
  return sum;
}

}  // namespace

Matrix AllanEstimateCovariance(const std::vector<AllanTerm>& terms, const std::vector<double>& tau,
                               double tau0, long long samples) {
  if (!(std::isfinite(tau0) && tau0 > 0.0)) throw InputError("Allan covariance: tau0 must be > 0");
  const Eigen::Index n = static_cast<Eigen::Index>(tau.size());
  std::vector<double> a(tau.size()), T(tau.size());
  for (size_t i = 0; i < tau.size(); ++i) {
    if (!(std::isfinite(tau[i]) && tau[i] >= tau0 && 2.0 * tau[i] < samples * tau0))
      throw InputError("Allan covariance: every tau must be in [tau0, N tau0 / 2)");
    a[i] = AllanModelVariance(terms, tau[i]);
    if (!(a[i] > 0.0)) throw InputError("Allan covariance: the model's Allan variance must be > 0");
    T[i] = samples * tau0 - 2.0 * tau[i];  // the span of the second differences
  }
  Matrix C(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i; j < n; ++j) {
      const double ts = std::min(tau[i], tau[j]), tl = std::max(tau[i], tau[j]);
      const double I = PairIntegral(terms, ts, tl, tau0);
      C(i, j) = C(j, i) = 2.0 / std::sqrt(T[i] * T[j]) / M_PI * I /
                          (4.0 * tau[i] * tau[i] * tau[j] * tau[j] * a[i] * a[j]);
    }
  return C;
}

}  // namespace covprop
