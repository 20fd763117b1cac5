/// \file
/// Iterative dense Lyapunov/Stein methods: Smith, doubling, Cayley transform, sign function.
/// The math and the stopping rules are in docs/iterative-methods.md.

#include "covprop/solvers/internal/iterative.hpp"
#include "covprop/core/internal/symmetric.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>

namespace covprop::internal {
namespace {

using Eigen::Index;

constexpr double kEps = std::numeric_limits<double>::epsilon();
/// ||P_k||_F beyond this multiple of ||Q||_F means divergence: a convergent series with such a
/// ratio would need 1 - rho(A) far below eps (and the answer would be meaningless anyway).
constexpr double kGrowthLimit = 1e30;
/// ||A^(2^k)||_F beyond this in doubling means rho(A) >= 1 (transient growth of a stable matrix
/// is never anywhere near this).
constexpr double kDoublingNormLimit = 1e150;
/// Smith's rounding floor factor: the change is noise once below 16 eps (1 + ||A||_F^2).
constexpr double kSmithFloorFactor = 4.0;
/// Spectral radius of the Cayley transform from which a slow-convergence warning is given.
constexpr double kSlowRadius = 0.99;
/// Sign function: determinant scaling is switched off once the relative change is below this.
constexpr double kScalingOff = 1e-2;
/// Sign function: ||Z + I||_1 above this after convergence means sign(F) != -I. Any other sign
/// matrix S has ||S + I|| >= 2 (S + I is twice a nonzero projector).
constexpr double kSignStableLimit = 0.5;

std::string Fmt(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

std::string Num(double value) { return Fmt("%.3g", value); }

/// Frobenius norm that does not overflow for entries above 1e154 (the fast path squares them).
template <typename Derived>
double SafeNorm(const Eigen::MatrixBase<Derived>& x) {
  const double value = x.norm();
  if (std::isfinite(value)) return value;
  return x.eval().stableNorm();  // rare: inf from overflow, or a genuine inf/NaN (kept)
}

/// Induced 1-norm (largest absolute column sum).
template <typename Derived>
double Norm1(const Eigen::MatrixBase<Derived>& x) {
  if (x.size() == 0) return 0.0;
  return x.cwiseAbs().colwise().sum().maxCoeff();
}

bool IsExactlySymmetric(const Matrix& Q) {
  const Index n = Q.rows();
  for (Index j = 0; j < n; ++j)
    for (Index i = j + 1; i < n; ++i)
      if (Q(i, j) != Q(j, i)) return false;
  return true;
}

/// Copies the strictly lower triangle onto the upper one.
void MirrorLower(Matrix* M) {
  const Index n = M->rows();
  for (Index j = 1; j < n; ++j)
    for (Index i = 0; i < j; ++i) (*M)(i, j) = (*M)(j, i);
}

/// dst += alpha X Y^T. When the result is known to be symmetric (sym), its lower triangle is
/// mirrored onto the upper one, so dst stays exactly symmetric.
void AddProductTransposed(const Matrix& X, const Matrix& Y, bool sym, double alpha, Matrix* dst) {
#ifdef EIGEN_USE_BLAS
  // The library's products go to an optimized BLAS; its full gemm is faster (measured: 3-4x at
  // n = 500) than Eigen's own kernel for only one triangle, so form it all and mirror.
  dst->noalias() += alpha * X * Y.transpose();
#else
  if (sym) {
    dst->triangularView<Eigen::Lower>() += alpha * X * Y.transpose();  // half the flops
  } else {
    dst->noalias() += alpha * X * Y.transpose();
  }
#endif
  if (sym) MirrorLower(dst);
}

/// Deterministic start vector for power iterations with components in every direction.
Vector StartVector(Index n) {
  Vector v(n);
  for (Index i = 0; i < n; ++i) v(i) = 1.0 + 0.5 * std::sin(1.0 + 2.0 * static_cast<double>(i));
  return v / v.norm();
}

/// Lower estimate of sigma_max(F) by power iteration on F^T F.
double SigmaMaxEstimate(const Matrix& F, int steps = 12) {
  Vector v = StartVector(F.rows());
  Vector w(F.rows());
  for (int k = 0; k < steps; ++k) {
    w.noalias() = F * v;
    v.noalias() = F.transpose() * w;
    const double nv = v.norm();
    if (!(nv > 0) || !std::isfinite(nv)) break;
    v /= nv;
  }
  return (F * v).norm();
}

/// Upper estimate of sigma_min(F) = 1/||F^{-1}||_2 by power iteration on (F^T F)^{-1}.
double SigmaMinEstimate(const Eigen::PartialPivLU<Matrix>& lu, int steps = 12) {
  Vector v = StartVector(lu.rows());
  Vector w(lu.rows());
  for (int k = 0; k < steps; ++k) {
    w = lu.transpose().solve(v);
    v = lu.solve(w);
    const double nv = v.norm();
    if (!(nv > 0) || !std::isfinite(nv)) break;
    v /= nv;
  }
  const double ninv = lu.solve(v).norm();
  return ninv > 0 ? 1.0 / ninv : std::numeric_limits<double>::infinity();
}

/// Estimate of the spectral radius by the growth rate of a power iteration (O(n^2) per step).
double SpectralRadiusEstimate(const Matrix& A, int warmup = 20, int steps = 20) {
  Vector v = StartVector(A.rows());
  Vector w(A.rows());
  double log_growth = 0.0;
  for (int k = 0; k < warmup + steps; ++k) {
    w.noalias() = A * v;
    const double nw = w.norm();
    if (!(nw > 0)) return 0.0;
    if (!std::isfinite(nw)) return std::numeric_limits<double>::infinity();
    if (k >= warmup) log_growth += std::log(nw);
    v = w / nw;
  }
  return std::exp(log_growth / steps);
}

/// rho of the Cayley transform for shift p: max_i |(l_i + p) / (l_i - p)|.
double CayleyRadius(const ComplexVector& eigenvalues, double p) {
  double rho = 0.0;
  for (Index i = 0; i < eigenvalues.size(); ++i) {
    const std::complex<double> l = eigenvalues(i);
    rho = std::max(rho, std::abs(l + p) / std::abs(l - p));
  }
  return rho;
}

/// The single shift minimizing rho(A_c). Each term |(l + p)/(l - p)| (Re l < 0) decreases in p up
/// to p = |l| and increases after it, so their maximum is unimodal on [min |l|, max |l|]: golden
/// section search in log p.
double OptimalShift(const ComplexVector& eigenvalues) {
  double lo = std::numeric_limits<double>::infinity();
  double hi = 0.0;
  for (Index i = 0; i < eigenvalues.size(); ++i) {
    lo = std::min(lo, std::abs(eigenvalues(i)));
    hi = std::max(hi, std::abs(eigenvalues(i)));
  }
  double a = std::log(lo);
  double b = std::log(hi);
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = b - g * (b - a);
  double x2 = a + g * (b - a);
  double f1 = CayleyRadius(eigenvalues, std::exp(x1));
  double f2 = CayleyRadius(eigenvalues, std::exp(x2));
  for (int k = 0; k < 80 && b - a > 1e-10; ++k) {
    if (f1 <= f2) {
      b = x2;
      x2 = x1;
      f2 = f1;
      x1 = b - g * (b - a);
      f1 = CayleyRadius(eigenvalues, std::exp(x1));
    } else {
      a = x1;
      x1 = x2;
      f1 = f2;
      x2 = a + g * (b - a);
      f2 = CayleyRadius(eigenvalues, std::exp(x2));
    }
  }
  return std::exp(0.5 * (a + b));
}

/// Shared argument checks. `a_name` is "A" (Stein) or "F" (continuous).
bool Validate(const std::string& who, const char* a_name, const Matrix& A, const Matrix& Q,
              double tol, int max_iterations, Matrix* P, IterationResult* result) {
  std::string error;
  if (P == nullptr) {
    error = "the output matrix P is null";
  } else if (A.rows() != A.cols()) {
    error = std::string(a_name) + " is " + std::to_string(A.rows()) + " x " +
            std::to_string(A.cols()) + ", not square";
  } else if (Q.rows() != A.rows() || Q.cols() != A.rows()) {
    error = "Q is " + std::to_string(Q.rows()) + " x " + std::to_string(Q.cols()) +
            ", expected " + std::to_string(A.rows()) + " x " + std::to_string(A.rows());
  } else if (!(tol >= 0.0) || !std::isfinite(tol)) {
    error = "the tolerance must be a finite number >= 0, got " + Num(tol);
  } else if (max_iterations < 0) {
    error = "max_iterations must be >= 0, got " + std::to_string(max_iterations);
  } else if (!A.allFinite()) {
    error = std::string(a_name) + " has non-finite entries";
  } else if (!Q.allFinite()) {
    error = "Q has non-finite entries";
  }
  if (error.empty()) return true;
  result->converged = false;
  result->message = who + ": " + error;
  return false;
}

enum class Outcome { kConverged, kStagnated, kCap, kDiverged, kNonFinite };

struct CoreRun {
  Outcome outcome = Outcome::kCap;
  int iterations = 0;
  double change = 0.0;  ///< last relative change (Smith) or relative increment (doubling)
  std::string detail;   ///< what diverged, for the message
};

/// Smith's fixed-point iteration for P = A P A^T + Q.
CoreRun RunSmith(const Matrix& A, const Matrix& Q, bool sym, double tol, int max_iterations,
                 Matrix* P) {
  const Index n = A.rows();
  CoreRun run;
  *P = Q;
  const double q_norm = SafeNorm(Q);
  if (q_norm == 0.0) {  // P = 0 exactly
    run.outcome = Outcome::kConverged;
    return run;
  }
  // P_{k+1} - P_k is computed with an error of about eps (||A||^2 ||P|| + ||Q||): below a small
  // multiple of that the change is noise and cannot be driven lower.
  // Capped so that a badly scaled A (or an overflowing norm) can never pass a diverging
  // iteration, whose relative change tends to 1 - 1/rho^2, as converged.
  const double a_norm = SafeNorm(A);
  const double floor = std::min(kSmithFloorFactor * kEps * (1.0 + a_norm * a_norm), 1e-8);
  Matrix W(n, n);
  Matrix next(n, n);
  double previous = std::numeric_limits<double>::infinity();
  for (int k = 1; k <= max_iterations; ++k) {
    W.noalias() = A * (*P);
    next = Q;
    AddProductTransposed(W, A, sym, 1.0, &next);
    const double p_norm = SafeNorm(next);
    const double change = SafeNorm(next - *P);
    P->swap(next);
    run.iterations = k;
    if (!std::isfinite(p_norm) || !std::isfinite(change)) {
      run.outcome = Outcome::kNonFinite;
      return run;
    }
    run.change = p_norm > 0 ? change / p_norm : (change == 0 ? 0.0 : 1.0);
    // Linear convergence: the changes shrink by r ~ rho(A)^2 a step, so the part of the series
    // not yet summed is about change r / (1 - r), which can exceed the last change by orders
    // of magnitude when rho is close to 1. Stop on that estimate, not on the change alone.
    const double r = std::isfinite(previous) && previous > 0 ? change / previous : 1.0;
    const double tail = r < 1.0 ? change * r / (1.0 - r) : std::numeric_limits<double>::infinity();
    if (change == 0.0 || (k > 1 && tail <= tol * p_norm)) {
      run.outcome = Outcome::kConverged;
      return run;
    }
    if (change <= floor * p_norm && change >= previous) {
      run.outcome = Outcome::kStagnated;
      return run;
    }
    if (p_norm > kGrowthLimit * q_norm) {
      run.outcome = Outcome::kDiverged;
      run.detail = "||P_k||_F > 1e30 ||Q||_F";
      return run;
    }
    previous = change;
  }
  run.outcome = Outcome::kCap;
  return run;
}

/// Doubling: P_{k+1} = P_k + A_k P_k A_k^T, A_{k+1} = A_k^2.
CoreRun RunDoubling(const Matrix& A, const Matrix& Q, bool sym, double tol, int max_iterations,
                    Matrix* P) {
  const Index n = A.rows();
  CoreRun run;
  *P = Q;
  const double q_norm = SafeNorm(Q);
  const double a_norm = SafeNorm(A);
  // ||A P A^T||_F <= ||A||_F^2 ||P||_F: with ||A||_F^2 <= tol every increment is negligible.
  if (q_norm == 0.0 || a_norm * a_norm <= tol) {
    run.outcome = Outcome::kConverged;
    return run;
  }
  Matrix Ak = A;
  Matrix W(n, n);
  Matrix T(n, n);
  for (int k = 1; k <= max_iterations; ++k) {
    W.noalias() = Ak * (*P);
    T.setZero();
    AddProductTransposed(W, Ak, sym, 1.0, &T);
    *P += T;
    const double increment = SafeNorm(T);
    const double p_norm = SafeNorm(*P);
    run.iterations = k;
    if (!std::isfinite(increment) || !std::isfinite(p_norm)) {
      run.outcome = Outcome::kNonFinite;
      return run;
    }
    run.change = p_norm > 0 ? increment / p_norm : (increment == 0 ? 0.0 : 1.0);
    if (increment <= tol * p_norm) {
      run.outcome = Outcome::kConverged;
      return run;
    }
    if (p_norm > kGrowthLimit * q_norm) {
      run.outcome = Outcome::kDiverged;
      run.detail = "||P_k||_F > 1e30 ||Q||_F";
      return run;
    }
    if (k == max_iterations) break;  // A_{k+1} would not be used
    W.noalias() = Ak * Ak;
    Ak.swap(W);
    const double ak_norm = SafeNorm(Ak);
    if (!std::isfinite(ak_norm) || ak_norm > kDoublingNormLimit) {
      run.outcome = Outcome::kDiverged;
      run.detail = "||A^(2^k)||_F > 1e150";
      return run;
    }
    if (ak_norm * ak_norm <= tol) {  // includes underflow to 0: the rest of the series is below tol
      run.outcome = Outcome::kConverged;
      return run;
    }
  }
  run.outcome = Outcome::kCap;
  return run;
}

/// Fills result from a core run. `who` names the method ("Smith", "Cayley/doubling", ...);
/// `cayley` switches the hints from A to F.
void Report(const CoreRun& run, const std::string& who, bool cayley, int max_iterations,
            IterationResult* result) {
  result->iterations = run.iterations;
  const std::string after = " after " + std::to_string(run.iterations) + " iterations";
  switch (run.outcome) {
    case Outcome::kConverged:
      result->converged = true;
      return;
    case Outcome::kStagnated:  // the residual is at rounding level: as good as it gets
      result->converged = true;
      return;
    case Outcome::kCap:
      result->converged = false;
      result->message = who + ": no convergence after " + std::to_string(max_iterations) +
                        " iterations (spectral radius too close to 1?" +
                        (cayley ? " F may have eigenvalues near the imaginary axis)" : ")");
      return;
    case Outcome::kDiverged:
      result->converged = false;
      result->message = who + ": diverges (" + run.detail + after + "): " +
                        (cayley ? "F is not stable (an eigenvalue with Re l >= 0)"
                                : "A has an eigenvalue with |l| >= 1");
      return;
    case Outcome::kNonFinite:
      result->converged = false;
      result->message = who + ": non-finite iterate" + after + " (overflow: " +
                        (cayley ? "F not stable?)" : "an eigenvalue of A with |l| >= 1?)");
      return;
  }
}

IterationResult SteinDriver(const std::string& who, bool doubling, const Matrix& A,
                            const Matrix& Q, double tol, int max_iterations, Matrix* P) {
  IterationResult result;
  if (!Validate(who, "A", A, Q, tol, max_iterations, P, &result)) return result;
  if (A.rows() == 0) {
    P->resize(0, 0);
    result.converged = true;
    return result;
  }
  const bool sym = IsExactlySymmetric(Q);
  const CoreRun run = doubling ? RunDoubling(A, Q, sym, tol, max_iterations, P)
                               : RunSmith(A, Q, sym, tol, max_iterations, P);
  Report(run, who, false, max_iterations, &result);
  return result;
}

}  // namespace

IterationResult SmithStein(const Matrix& A, const Matrix& Q, double tol, int max_iterations,
                           Matrix* P) {
  return SteinDriver("Smith", false, A, Q, tol, max_iterations, P);
}

IterationResult DoublingStein(const Matrix& A, const Matrix& Q, double tol, int max_iterations,
                              Matrix* P) {
  return SteinDriver("Doubling", true, A, Q, tol, max_iterations, P);
}

IterationResult CayleyContinuous(const Matrix& F, const Matrix& Q, double shift, bool doubling,
                                 double tol, int max_iterations, Matrix* P,
                                 const ComplexVector* eigenvalues) {
  const std::string who = doubling ? "Cayley/doubling" : "Cayley/Smith";
  IterationResult result;
  if (!Validate(who, "F", F, Q, tol, max_iterations, P, &result)) return result;
  if (!(shift >= 0.0) || !std::isfinite(shift)) {
    result.message = who + ": the shift must be a finite number >= 0 (0: automatic), got " +
                     Num(shift);
    return result;
  }
  const Index n = F.rows();
  if (eigenvalues != nullptr) {
    if (eigenvalues->size() != n) {
      result.message = who + ": " + std::to_string(eigenvalues->size()) +
                       " eigenvalues given for n = " + std::to_string(n);
      return result;
    }
    for (Index i = 0; i < n; ++i) {
      const std::complex<double> l = (*eigenvalues)(i);
      if (!std::isfinite(l.real()) || !std::isfinite(l.imag())) {
        result.message = who + ": non-finite eigenvalue given";
        return result;
      }
      if (l.real() >= 0.0) {
        result.message = who + ": F is not stable (eigenvalue " + Num(l.real()) +
                         (l.imag() < 0 ? " - " : " + ") + Num(std::abs(l.imag())) +
                         "i has Re l >= 0)";
        return result;
      }
    }
  }
  if (n == 0) {
    P->resize(0, 0);
    result.shift = shift > 0 ? shift : 1.0;
    result.converged = true;
    return result;
  }

  double p = shift;
  if (p == 0.0) {
    if (eigenvalues != nullptr) {
      p = OptimalShift(*eigenvalues);
    } else {
      // sigma_min(F) <= |l_i| <= sigma_max(F): the geometric mean of the (inner) estimates
      // approximates sqrt(|l|_max |l|_min), the optimal shift for a real spectrum.
      const Eigen::PartialPivLU<Matrix> lu_f(F);
      if (!(lu_f.matrixLU().diagonal().cwiseAbs().minCoeff() > 0.0)) {
        result.message = who + ": F is singular (eigenvalue 0): F is not stable";
        return result;
      }
      p = std::sqrt(SigmaMaxEstimate(F) * SigmaMinEstimate(lu_f));
    }
    if (!(p > 0.0) || !std::isfinite(p)) {
      result.message = who + ": no usable automatic shift (F singular or badly scaled)";
      return result;
    }
  }
  result.shift = p;

  Matrix shifted = F;
  shifted.diagonal().array() -= p;
  const Eigen::PartialPivLU<Matrix> lu(shifted);
  // Eigen's rcond() estimate can miss an exactly zero pivot (it then reports 1), so the pivot
  // ratio min|u_ii| / max|u_ii| (>= 1/kappa(U)) is checked as well.
  const Vector pivots = lu.matrixLU().diagonal().cwiseAbs();
  const double pivot_ratio =
      pivots.maxCoeff() > 0.0 ? pivots.minCoeff() / pivots.maxCoeff() : 0.0;  // NaN-safe
  const double rcond = std::min(lu.rcond(), pivot_ratio);
  if (!(rcond > static_cast<double>(n) * kEps)) {
    result.message = who + ": F - pI is (near) singular (rcond " + Num(rcond) + ") for p = " +
                     Num(p) + ": F has an eigenvalue near p (F not stable?)";
    return result;
  }
  if (rcond < 1e-8) {
    result.warnings.push_back(who + ": F - pI is ill conditioned (rcond " + Num(rcond) +
                              ", p = " + Num(p) + "): accuracy may suffer");
  }
  // A_c = (F - pI)^{-1} (F + pI);  Q_c = 2p M Q M^T = 2p (M (M Q)^T)^T with M = (F - pI)^{-1}.
  shifted.diagonal().array() += 2.0 * p;
  const Matrix Ac = lu.solve(shifted);
  const Matrix MQ = lu.solve(Q);
  Matrix Qc = (2.0 * p) * lu.solve(MQ.transpose()).transpose();
  const bool sym = IsExactlySymmetric(Q);
  if (sym) Symmetrize(&Qc);  // symmetric in exact arithmetic
  if (!Ac.allFinite() || !Qc.allFinite()) {
    result.message = who + ": non-finite Cayley transform (p = " + Num(p) + ")";
    return result;
  }
  const double rho = eigenvalues != nullptr ? CayleyRadius(*eigenvalues, p)
                                            : SpectralRadiusEstimate(Ac);
  if (rho >= kSlowRadius) {
    result.warnings.push_back(
        who + ": spectral radius of the Cayley transform " + (eigenvalues ? "" : "about ") +
        Fmt("%.6f", rho) + " (p = " + Num(p) + ")" +
        (rho >= 1.0 ? ": F may not be stable"
                    : ": slow convergence (eigenvalues of F near the imaginary axis or spread "
                      "over many decades)"));
  }
  const CoreRun run = doubling ? RunDoubling(Ac, Qc, sym, tol, max_iterations, P)
                               : RunSmith(Ac, Qc, sym, tol, max_iterations, P);
  Report(run, who, true, max_iterations, &result);
  return result;
}

IterationResult SignContinuous(const Matrix& F, const Matrix& Q, double tol, int max_iterations,
                               Matrix* P) {
  const std::string who = "sign function";
  IterationResult result;
  if (!Validate(who, "F", F, Q, tol, max_iterations, P, &result)) return result;
  const Index n = F.rows();
  if (n == 0) {
    P->resize(0, 0);
    result.converged = true;
    return result;
  }
  const bool sym = IsExactlySymmetric(Q);
  // The change of Z cannot fall much below n eps; quadratic convergence makes one step after a
  // change <= sqrt(tol_z) enough.
  const double tol_z = std::max(tol, 4.0 * static_cast<double>(n) * kEps);
  const double tol_last = std::sqrt(tol_z);

  Matrix Z = F;
  Matrix C = Q;
  Matrix Z_inv(n, n);
  Matrix W(n, n);
  Matrix Z_next(n, n);
  Matrix C_next(n, n);
  Eigen::PartialPivLU<Matrix> lu(n);
  bool scaling = true;
  bool last_step = false;
  bool done = false;
  for (int k = 1; k <= max_iterations; ++k) {
    lu.compute(Z);
    // log |det Z| from the pivots: no overflow or underflow for any n.
    double log_det = 0.0;
    bool singular = false;
    for (Index i = 0; i < n; ++i) {
      const double u = std::abs(lu.matrixLU()(i, i));
      if (!(u > 0.0) || !std::isfinite(u)) {
        singular = true;
        break;
      }
      log_det += std::log(u);
    }
    if (singular) {
      result.iterations = k - 1;
      result.message = who + ": singular iterate after " + std::to_string(k - 1) +
                       " iterations (F has an eigenvalue on or near the imaginary axis?)";
      *P = 0.5 * C;
      return result;
    }
    const double c = scaling ? std::exp(log_det / static_cast<double>(n)) : 1.0;
    Z_inv = lu.inverse();
    // C_{k+1} = (C_k / c + c Z^{-1} C_k Z^{-T}) / 2
    W.noalias() = Z_inv * C;
    C_next = (0.5 / c) * C;
    AddProductTransposed(W, Z_inv, sym, 0.5 * c, &C_next);
    // Z_{k+1} = (Z_k / c + c Z_k^{-1}) / 2
    Z_next = (0.5 / c) * Z + (0.5 * c) * Z_inv;
    const double z_norm = Norm1(Z_next);
    // Z_{k+1} = 0 (e.g. F with eigenvalues +-i) is caught as a singular iterate next time round.
    const double delta = z_norm > 0 ? Norm1(Z_next - Z) / z_norm
                                    : std::numeric_limits<double>::infinity();
    Z.swap(Z_next);
    C.swap(C_next);
    result.iterations = k;
    if (!Z.allFinite() || !C.allFinite()) {
      result.message = who + ": non-finite iterate after " + std::to_string(k) + " iterations";
      *P = 0.5 * C;
      return result;
    }
    if (last_step || delta <= tol_z) {
      done = true;
      break;
    }
    if (scaling) {
      if (delta <= kScalingOff) scaling = false;  // near convergence scaling only slows it
    } else if (delta <= tol_last) {
      last_step = true;
    }
  }
  *P = 0.5 * C;
  if (!done) {
    result.message = who + ": no convergence after " + std::to_string(max_iterations) +
                     " iterations (eigenvalues of F near the imaginary axis?)";
    return result;
  }
  Z.diagonal().array() += 1.0;
  if (Norm1(Z) > kSignStableLimit) {
    // Z + I = 2 x (projector on the unstable invariant subspace): its trace counts them.
    const double unstable = std::round(0.5 * Z.trace());
    result.message = who + ": F is not stable (sign(F) has about " + Num(unstable) +
                     " eigenvalues +1, i.e. Re l > 0)";
    return result;
  }
  result.converged = true;
  return result;
}

}  // namespace covprop::internal
