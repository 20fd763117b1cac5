// The state scaling of the dense Riccati solve: P = d^2 Pt with d a power of 2, chosen from a
// scalar model of the equation so that Pt is of order 1. docs/riccati.md#scaling.
#include <cmath>
#include <limits>

#include "covprop/solvers/internal/riccati.hpp"

namespace covprop::internal {

namespace {

// The scaling is applied only when the estimated ||P|| is outside [2^-2k, 2^2k] (about 1e-12 ..
// 1e12) for this k. Within, the Schur method's Z11 (its entries about 1 / ||P|| of Z21's) keeps
// enough digits for the refinement (CAREX 2.6 still refines to rounding from ||P|| = 2^48), and
// the problem stays bitwise unchanged. The scalar model's ||P|| can be far off for a non-normal
// A (DAREX 2.1, r = 1e8: 2.9e9 against 1.3e5), which this margin absorbs.
constexpr int kScalingMinExponent = 20;
// |e| at most this: d^2 Q and d^-2 Q stay far from overflow and underflow.
constexpr int kScalingMaxExponent = 256;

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

int StateScalingExponent(const RiccatiProblem& pr) {
  // Without R^{-1} (a singular R, discrete) there is no G to weigh against Qt: no scaling.
  if (!pr.r_definite || pr.n == 0) return 0;
  const double a = pr.At.norm(), g = pr.G.norm(), q = pr.Qt.norm();
  if (!(g > 0.0) || !std::isfinite(a) || !std::isfinite(g) || !std::isfinite(q)) return 0;
  const double x = ScalarRiccatiRoot(pr.continuous, a, g, q);
  if (!(x > 0.0) || !std::isfinite(x)) return 0;
  // d = 2^e with d^2 the nearest power of 4 to x.
  const int e = static_cast<int>(std::lround(0.5 * std::log2(x)));
  if (std::abs(e) < kScalingMinExponent) return 0;
  return std::max(-kScalingMaxExponent, std::min(kScalingMaxExponent, e));
}

void ApplyStateScaling(RiccatiProblem* pr, int e) {
  pr->scale_exponent = e;
  if (e == 0) return;
  // Exact (powers of 2): C d, Q d^-2, S d^-1 of the original data and of the standard form;
  // A, E, R, At (Ss R^-1 C is unchanged) and the Hamiltonian's size pr->scale stay as they are.
  pr->scaled_C = *pr->C * std::ldexp(1.0, e);
  pr->scaled_Q = *pr->Q * std::ldexp(1.0, -2 * e);
  pr->C = &pr->scaled_C;
  pr->Q = &pr->scaled_Q;
  if (pr->S) {
    pr->scaled_S = *pr->S * std::ldexp(1.0, -e);
    pr->S = &pr->scaled_S;
  }
  pr->Qs *= std::ldexp(1.0, -2 * e);
  pr->Ss *= std::ldexp(1.0, -e);
  if (pr->r_definite) {
    pr->Qt *= std::ldexp(1.0, -2 * e);
    pr->G *= std::ldexp(1.0, 2 * e);
  }
}

}  // namespace covprop::internal
