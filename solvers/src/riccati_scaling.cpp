// The state scaling of the dense Riccati solve, P = D Pt D with D = diag(2^k_i): a symplectic
// balancing of the Hamiltonian per state, and a uniform factor from a scalar model of the
// equation so that Pt is of order 1. docs/riccati.md#scaling.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "covprop/solvers/internal/riccati.hpp"

namespace covprop::internal {

using Eigen::Index;

namespace {

// The scaling is applied only when the estimated ||P|| is outside [2^-2k, 2^2k] (about 1e-12 ..
// 1e12) for this k. Within, the Schur method's Z11 (its entries about 1 / ||P|| of Z21's) keeps
// enough digits for the refinement (CAREX 2.6 still refines to rounding from ||P|| = 2^48), and
// the problem stays bitwise unchanged. The scalar model's ||P|| can be far off for a non-normal
// A (DAREX 2.1, r = 1e8: 2.9e9 against 1.3e5), which this margin absorbs.
constexpr int kScalingMinExponent = 20;
// |e| at most this: d^2 Q and d^-2 Q stay far from overflow and underflow.
constexpr int kScalingMaxExponent = 256;
// The per-state balancing is applied only when its exponents spread over at least this (state
// scales differing by 2^16 or more): milder imbalances leave the problem bitwise unchanged.
constexpr int kBalanceMinSpread = 16;
constexpr int kBalanceMaxSweeps = 64;

// The positive root x of the scalar equation with |At| = a, |G| = g, |Qt| = q (g > 0):
//   continuous  2 a x - g x^2 + q = 0,   x = (a + sqrt(a^2 + g q)) / g;
//   discrete    x = a^2 x / (1 + g x) + q,   g x^2 - b x - q = 0 with b = a^2 + g q - 1.
// Written without cancellation. 0 when q = 0 and the open loop is small.
double ScalarRiccatiRoot(bool continuous, double a, double g, double q) {
  if (continuous) return (a + std::hypot(a, std::sqrt(g) * std::sqrt(q))) / g;
  const double b = a * a + g * q - 1.0;
  const double root = std::hypot(b, 2.0 * std::sqrt(g) * std::sqrt(q));
  return b >= 0.0 ? (b + root) / (2.0 * g) : (root > -b ? 2.0 * q / (root - b) : 0.0);
}

}  // namespace

std::vector<int> StateScalingExponents(const RiccatiProblem& pr) {
  // Without R^{-1} (a singular R, discrete) there is no G to weigh against Qt: no scaling.
  const Index n = pr.n;
  if (!pr.r_definite || n == 0) return {};
  if (!pr.At.allFinite() || !pr.G.allFinite() || !pr.Qt.allFinite()) return {};
  // Per state: balance the Hamiltonian [At^T, -G; -Qt, -At] by the symplectic diag(D^-1, D).
  // Scaling state i by f multiplies At's column i (off the diagonal) and G's row i by f, At's
  // row i and Qt's row i by 1/f; as in LAPACK's dgebal, f is the power of 2 that brings the
  // two groups' 1-norms closest, taken when it lowers their sum by 5%.
  std::vector<int> k(static_cast<std::size_t>(n), 0);
  Eigen::VectorXd d = Eigen::VectorXd::Ones(n);
  for (int sweep = 0, changed = 1; changed && sweep < kBalanceMaxSweeps; ++sweep) {
    changed = 0;
    for (Index i = 0; i < n; ++i) {
      double up = 0.0, down = 0.0;
      for (Index j = 0; j < n; ++j) {
        const double dij = d(i) / d(j);
        if (j != i) {
          up += std::abs(pr.At(j, i)) * dij;
          down += std::abs(pr.At(i, j)) / dij;
        }
        up += std::abs(pr.G(i, j)) * d(i) * d(j);
        down += std::abs(pr.Qt(i, j)) / (d(i) * d(j));
      }
      if (!(up > 0.0) || !(down > 0.0) || !std::isfinite(up + down)) continue;
      const double sum = up + down;
      int step = 0;
      while (up < 0.5 * down && step < kScalingMaxExponent) up *= 2.0, down *= 0.5, ++step;
      while (up >= 2.0 * down && step > -kScalingMaxExponent) up *= 0.5, down *= 2.0, --step;
      if (step == 0 || !(up + down < 0.95 * sum)) continue;
      int& ki = k[static_cast<std::size_t>(i)];
      const int next = std::max(-kScalingMaxExponent, std::min(kScalingMaxExponent, ki + step));
      if (next == ki) continue;  // at the bound: d stays far from overflow
      ki = next;
      d(i) = std::ldexp(1.0, ki);
      changed = 1;
    }
  }
  const auto [lo, hi] = std::minmax_element(k.begin(), k.end());
  if (*hi - *lo < kBalanceMinSpread) {
    std::fill(k.begin(), k.end(), 0);
    d.setOnes();
  }
  // Uniform: the scalar model's ||P|| on the balanced problem (norms of D^-1 At D, D G D,
  // D^-1 Qt D^-1).
  double a2 = 0.0, g2 = 0.0, q2 = 0.0;
  for (Index j = 0; j < n; ++j)
    for (Index i = 0; i < n; ++i) {
      a2 += std::pow(pr.At(i, j) * d(j) / d(i), 2);
      g2 += std::pow(pr.G(i, j) * d(i) * d(j), 2);
      q2 += std::pow(pr.Qt(i, j) / (d(i) * d(j)), 2);
    }
  const double a = std::sqrt(a2), g = std::sqrt(g2), q = std::sqrt(q2);
  int e = 0;
  if (g > 0.0 && std::isfinite(a) && std::isfinite(g) && std::isfinite(q)) {
    const double x = ScalarRiccatiRoot(pr.continuous, a, g, q);
    // d = 2^e with d^2 the nearest power of 4 to x.
    if (x > 0.0 && std::isfinite(x)) e = static_cast<int>(std::lround(0.5 * std::log2(x)));
    if (std::abs(e) < kScalingMinExponent) e = 0;
  }
  bool any = false;
  for (int& ki : k) {
    ki = std::max(-kScalingMaxExponent, std::min(kScalingMaxExponent, ki + e));
    any = any || ki != 0;
  }
  if (!any) k.clear();
  return k;
}

}  // namespace covprop::internal
