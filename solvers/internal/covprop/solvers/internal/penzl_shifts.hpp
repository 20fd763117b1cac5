#pragma once
/// \file
/// Internal: Penzl's shift heuristic, shared by the low-rank ADI (Lyapunov) and RADI (Riccati)
/// solvers (docs/low-rank-adi.md, docs/riccati.md "Low-rank form: RADI"): Arnoldi Ritz values,
/// their normalization into candidates, the min-max selection, and the Ritz values of a
/// projected pencil. The Eigen eigen-decompositions live in one translation unit
/// (solvers/src/low_rank_ritz.cpp) that both solvers call.

#include <complex>
#include <functional>
#include <vector>

#include <Eigen/SparseCore>

#include "covprop/core/types.hpp"

namespace covprop::internal::penzl {

using Complex = std::complex<double>;
using SparseMatrix = Eigen::SparseMatrix<double>;

/// Arnoldi with two passes of classical Gram-Schmidt from `start`, at most `steps` steps (and
/// n); the eigenvalues of the Hessenberg matrix. Stops early at an invariant subspace or a
/// non-finite operator value; empty when no step was made or the eigensolver failed. With
/// `settle` > 0 it also stops once the largest |Ritz value| has changed by at most `settle`
/// (relative) in each of the last two steps (from step 6 on): all that Wachspress's shifts
/// need of a real spectrum is its two ends (docs/low-rank-adi.md#shifts).
std::vector<Complex> ArnoldiRitz(const std::function<Vector(const Vector&)>& op,
                                 const Vector& start, int steps, double settle = 0.0);

/// Ritz values of the pencil (A, E) (E = I when nullptr) on the span of the columns of Y
/// (orthonormalized by a rank-revealing QR).
std::vector<Complex> ProjectedRitz(const SparseMatrix& A, const SparseMatrix* E, const Matrix& Y);

/// A Ritz value as a candidate: its imaginary part dropped when the pencil is symmetric or the
/// part is below 1e-10 of its modulus.
inline Complex Realified(Complex z, bool symmetric) {
  if (symmetric || std::abs(z.imag()) <= 1e-10 * std::abs(z)) return {z.real(), 0.0};
  return z;
}

/// Appends z to the candidates as one of a conjugate pair (Im >= 0) unless it is there already
/// (to 1e-12 relative).
inline void AddCandidate(std::vector<Complex>* out, Complex z) {
  if (z.imag() < 0) z = std::conj(z);
  bool dup = false;
  for (const Complex& o : *out) dup = dup || std::abs(o - z) <= 1e-12 * std::abs(z);
  if (!dup) out->push_back(z);
}

/// |prod_{p in P} (t - p)/(t + conj p)| over a shift set with conjugates included.
double AdiRational(Complex t, const std::vector<Complex>& shifts);

/// Penzl's min-max choice of `count` shifts from the candidates (Re < 0; a complex candidate
/// stands for its conjugate pair and counts twice). Empty for no candidates.
std::vector<Complex> PenzlSelect(const std::vector<Complex>& candidates, int count);

/// Wachspress's optimal `count` real shifts for a real spectrum in [-b, -a], 0 < a <= b
/// (solvers/src/low_rank_wachspress.cpp): p_j = -b dn((2j - 1) K / (2 count), k) with
/// k^2 = 1 - (a/b)^2, the min-max solution of max_{t in [a, b]} prod_j |(t + p_j)/(t - p_j)|.
/// Ascending in modulus, duplicates (a = b) removed. docs/low-rank-adi.md, "Shifts".
std::vector<double> WachspressShifts(double a, double b, int count);

}  // namespace covprop::internal::penzl
