/// \file
/// Wachspress's optimal real ADI shifts for a real spectrum (internal/penzl_shifts.hpp;
/// docs/low-rank-adi.md, "Shifts"): the Jacobi elliptic function dn on the points
/// (2j - 1) K / (2J), by the arithmetic-geometric mean (Abramowitz & Stegun 16.4, 17.6).

#include <algorithm>
#include <cmath>
#include <vector>

#include "covprop/solvers/internal/penzl_shifts.hpp"

namespace covprop::internal::penzl {

namespace {

// Complementary modulus k' = a/b in (0, 1]: the AGM sequence a_i, b_i, c_i of (1, k').
struct AgmSequence {
  std::vector<double> a, c;
};

AgmSequence WachspressAgm(double kc) {
  AgmSequence s;
  double a = 1.0, b = kc, c = std::sqrt(std::max(0.0, (1.0 - kc) * (1.0 + kc)));
  s.a.push_back(a);
  s.c.push_back(c);
  for (int i = 0; i < 64 && c > 1e-17 * a; ++i) {
    const double an = 0.5 * (a + b), bn = std::sqrt(a * b);
    c = 0.5 * (a - b);
    a = an;
    b = bn;
    s.a.push_back(a);
    s.c.push_back(c);
  }
  return s;
}

// dn(u, k) from the AGM of (1, k'): phi_N = 2^N a_N u, phi_{i-1} = (phi_i + asin(c_i/a_i sin
// phi_i)) / 2, dn = cos(phi_0) / cos(phi_1 - phi_0) (A&S 16.4.3).
double WachspressDn(double u, const AgmSequence& s) {
  const int N = static_cast<int>(s.a.size()) - 1;
  if (N == 0) return 1.0;  // k = 0
  double phi = std::ldexp(s.a[N] * u, N), phi1 = phi;
  for (int i = N; i >= 1; --i) {
    phi1 = phi;
    phi = 0.5 * (phi + std::asin(std::clamp(s.c[i] / s.a[i] * std::sin(phi), -1.0, 1.0)));
  }
  return std::cos(phi) / std::cos(phi1 - phi);
}

}  // namespace

std::vector<double> WachspressShifts(double a, double b, int count) {
  std::vector<double> out;
  if (!(a > 0.0) || !(b >= a) || !std::isfinite(b) || count < 1) return out;
  const double kc = a / b;
  const AgmSequence s = WachspressAgm(kc);
  // K(k) = pi / (2 AGM(1, k')).
  const double K = std::acos(-1.0) / (2.0 * s.a.back());
  for (int j = 1; j <= count; ++j) {
    const double dn = WachspressDn((2.0 * j - 1.0) * K / (2.0 * count), s);
    // dn falls from 1 to k' on [0, K]: the shifts lie in [-b, -a]
    out.push_back(-b * std::clamp(dn, kc, 1.0));
  }
  std::sort(out.begin(), out.end(), [](double x, double y) { return -x < -y; });
  out.erase(std::unique(out.begin(), out.end(),
                        [](double x, double y) { return std::abs(x - y) <= 1e-12 * std::abs(x); }),
            out.end());
  return out;
}

}  // namespace covprop::internal::penzl
