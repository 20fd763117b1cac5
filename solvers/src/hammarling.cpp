// Hammarling's method: the Cholesky factor of the solution of a stable Lyapunov / Stein equation
// computed directly from a factor B of Q = B B^T, never forming Q or P.
//
// Route (docs/hammarling.md has the derivation):
//   1. real Schur form A = U T U^T  ->  complex Schur form A = W S W^H, W = U G, where G is block
//      diagonal with one 2x2 unitary per 2x2 block of T (S upper triangular);
//   2. an n x n upper-triangular R with R R^H = (W^H B)(W^H B)^H, by a real Householder QR of the
//      row-reversed U^T B, then G^H and one rotation per 2x2 block to restore triangularity;
//   3. Hammarling's column recursion on (S, R), from the last index to the first, giving an
//      upper-triangular X with S-basis solution X X^H; each step is an O(k^2) triangular solve
//      and an O(k^2) rank-one factor update by Givens rotations, so O(n^3) in all;
//   4. Z = W X; P = Z Z^H is real, so P = Re(Z) Re(Z)^T + Im(Z) Im(Z)^T and L = R^T from the QR of
//      the 2n x n matrix [Re(Z)^T; Im(Z)^T], with columns signed so that diag(L) >= 0.
#include "covprop/solvers/internal/hammarling.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

namespace covprop::internal {
namespace {

using Eigen::Index;
using Complex = std::complex<double>;
using ComplexMatrix = Eigen::MatrixXcd;
using ComplexColumn = Eigen::VectorXcd;

enum class EquationKind { kContinuous, kDiscrete };

/// One 2x2 unitary of the block-diagonal G (acting on indices k, k+1): W = U G.
struct BlockRotation {
  Index k;
  Eigen::Matrix2cd G;
};

void SetError(std::string* error, const std::string& message) {
  if (error) *error = message;
}

std::string FormatComplex(Complex z) {
  char buffer[96];
  std::snprintf(buffer, sizeof(buffer), "%.17g%+.17gi", z.real(), z.imag());
  return buffer;
}

std::string FormatReal(double v) {
  char buffer[48];
  std::snprintf(buffer, sizeof(buffer), "%.17g", v);
  return buffer;
}

/// Checks that T is n x n, finite and quasi-upper-triangular (no two adjacent nonzero
/// subdiagonal entries, nothing below the subdiagonal), and that U is n x n and finite.
bool ValidateSchur(const RealSchurForm& schur, std::string* error) {
  const Matrix& T = schur.T;
  const Index n = T.rows();
  if (T.cols() != n || schur.U.rows() != n || schur.U.cols() != n) {
    SetError(error, "Hammarling: Schur form has inconsistent dimensions (T " +
                        std::to_string(T.rows()) + "x" + std::to_string(T.cols()) + ", U " +
                        std::to_string(schur.U.rows()) + "x" + std::to_string(schur.U.cols()) +
                        ")");
    return false;
  }
  if (!T.allFinite() || !schur.U.allFinite()) {
    SetError(error, "Hammarling: Schur form has non-finite entries");
    return false;
  }
  for (Index j = 0; j < n; ++j) {
    for (Index i = j + 2; i < n; ++i) {
      if (T(i, j) != 0.0) {
        SetError(error, "Hammarling: T is not quasi-upper-triangular");
        return false;
      }
    }
    if (j + 2 < n && T(j + 1, j) != 0.0 && T(j + 2, j + 1) != 0.0) {
      SetError(error, "Hammarling: T has overlapping 2x2 blocks");
      return false;
    }
  }
  return true;
}

/// Eigenvalues (mu1, mu2) of the 2x2 block [[a, b], [c, d]] (c != 0) and a unitary G whose first
/// column is a unit eigenvector for mu1, so that G^H block G = [[mu1, *], [0, mu2]]. Works for
/// complex pairs (the LAPACK standardized case a = d, bc < 0, where mu = a +- i sqrt(|b|) sqrt(|c|)
/// is exact to rounding, as in LAPACK's dlanv2) and, for robustness, for real eigenvalues.
struct TwoByTwoTriangularization {
  Eigen::Matrix2cd G;
  Complex mu1, mu2;
};

TwoByTwoTriangularization TriangularizeTwoByTwo(double a, double b, double c, double d) {
  const double p = 0.5 * (a + d);
  const double q = 0.5 * (a - d);
  TwoByTwoTriangularization out;
  if (q == 0.0 && (b < 0.0) != (c < 0.0)) {
    const double omega = std::sqrt(std::abs(b)) * std::sqrt(std::abs(c));
    out.mu1 = Complex(p, omega);
    out.mu2 = Complex(p, -omega);
  } else {
    const double disc = q * q + b * c;
    if (disc < 0.0) {
      out.mu1 = Complex(p, std::sqrt(-disc));
      out.mu2 = std::conj(out.mu1);
    } else {
      // Real pair (not standardized input): the larger-magnitude root first, the other from the
      // determinant, avoiding cancellation.
      const double root = p + std::copysign(std::sqrt(disc), p);
      out.mu1 = root;
      out.mu2 = root != 0.0 ? (a * d - b * c) / root : 0.0;
    }
  }
  // Both (b, mu - a) and (mu - d, c) are eigenvectors for mu; take the larger one for accuracy.
  const Eigen::Vector2cd v1(Complex(b, 0.0), out.mu1 - a);
  const Eigen::Vector2cd v2(out.mu1 - d, Complex(c, 0.0));
  Eigen::Vector2cd v = v1.norm() >= v2.norm() ? v1 : v2;
  v /= v.norm();
  out.G << v(0), -std::conj(v(1)), v(1), std::conj(v(0));
  return out;
}

// The O(n^3) inner loops below use explicit real arithmetic on the (re, im) pairs that
// std::complex<double> is guaranteed to store: GCC's std::complex product carries a NaN-recovery
// branch (__muldc3) that blocks vectorization, and Eigen's complex axpy spilled the scalar.

/// y[0:len) -= alpha * v[0:len).
void ComplexAxpyMinus(Complex alpha, const Complex* v, Complex* y, Index len) {
  const double ar = alpha.real(), ai = alpha.imag();
  const double* vd = reinterpret_cast<const double*>(v);
  double* yd = reinterpret_cast<double*>(y);
  for (Index r = 0; r < len; ++r) {
    const double vr = vd[2 * r], vi = vd[2 * r + 1];
    yd[2 * r] -= ar * vr - ai * vi;
    yd[2 * r + 1] -= ar * vi + ai * vr;
  }
}

/// Column rotation [p q] <- [p q] Theta (Theta unitary) that makes q(i) = 0 and
/// p(i) = sqrt(|p(i)|^2 + |q(i)|^2) >= 0; rows 0..len-1 are touched.
/// Theta = (1/h) [[conj(a), -b], [conj(b), a]] with a = p(i), b = q(i), i.e.
/// p <- (conj(a) p + conj(b) q) / h,  q <- (a q - b p) / h.
void RotateToZero(Complex* p, Complex* q, Index len, Index i) {
  const Complex a = p[i];
  const Complex b = q[i];
  const double h = std::hypot(std::abs(a), std::abs(b));
  if (h == 0.0) return;
  const double ar = a.real() / h, ai = a.imag() / h, br = b.real() / h, bi = b.imag() / h;
  double* pd = reinterpret_cast<double*>(p);
  double* qd = reinterpret_cast<double*>(q);
  for (Index r = 0; r < len; ++r) {
    const double pr = pd[2 * r], pi = pd[2 * r + 1], qr = qd[2 * r], qi = qd[2 * r + 1];
    // conj(a) p + conj(b) q
    pd[2 * r] = ar * pr + ai * pi + br * qr + bi * qi;
    pd[2 * r + 1] = ar * pi - ai * pr + br * qi - bi * qr;
    // a q - b p
    qd[2 * r] = ar * qr - ai * qi - br * pr + bi * pi;
    qd[2 * r + 1] = ar * qi + ai * qr - br * pi - bi * pr;
  }
  p[i] = h;
  q[i] = 0.0;
}

/// S = G^H T G: complex upper-triangular Schur form of the quasi-triangular T.
void ToComplexSchur(const Matrix& T, ComplexMatrix* S, std::vector<BlockRotation>* rotations) {
  const Index n = T.rows();
  *S = T.cast<Complex>();
  rotations->clear();
  for (Index k = 0; k < n;) {
    if (SchurBlockSize(T, k) == 1) {
      ++k;
      continue;
    }
    const TwoByTwoTriangularization tri =
        TriangularizeTwoByTwo(T(k, k), T(k, k + 1), T(k + 1, k), T(k + 1, k + 1));
    const Eigen::Matrix2cd& G = tri.G;
    // Rows k, k+1 are zero left of column k; columns k, k+1 are zero below row k+1.
    S->block(k, k, 2, n - k) = (G.adjoint() * S->block(k, k, 2, n - k)).eval();
    S->block(0, k, k + 2, 2) = (S->block(0, k, k + 2, 2) * G).eval();
    // The transformed diagonal equals the eigenvalues up to rounding; use the directly computed
    // ones (a perturbation of the same size) so that stability is judged on exact values, e.g.
    // |l| = 1 exactly for a rotation block. The subdiagonal is rounding-level by construction.
    (*S)(k, k) = tri.mu1;
    (*S)(k + 1, k + 1) = tri.mu2;
    (*S)(k + 1, k) = 0.0;
    rotations->push_back({k, G});
    k += 2;
  }
}

/// Real n x n upper-triangular R0 with R0 R0^T = Bt Bt^T (Bt is n x m, any m >= 0): the QR of
/// (J Bt)^T = Q Rt (J the reversal) gives Bt Bt^T = J Rt^T Rt J = (J Rt^T J)(J Rt^T J)^T.
Matrix UpperFactorOfRows(const Matrix& Bt) {
  const Index n = Bt.rows(), m = Bt.cols();
  Matrix R0 = Matrix::Zero(n, n);
  if (n == 0 || m == 0) return R0;
  const Matrix M = Bt.colwise().reverse().transpose();  // m x n
  const Eigen::HouseholderQR<Matrix> qr(M);
  const Index r = std::min(m, n);
  Matrix Rt = Matrix::Zero(n, n);
  Rt.topRows(r) = qr.matrixQR().topRows(r).triangularView<Eigen::Upper>();
  R0 = Rt.transpose().reverse();  // (i, j) <- Rt(n-1-j, n-1-i): upper triangular
  return R0;
}

/// Hammarling's recursion on the complex triangular problem. On entry R (n x n, upper
/// triangular) with R R^H = C C^H; on exit X (upper triangular) with S-basis solution X X^H.
/// R is used as workspace.
void HammarlingRecursion(EquationKind kind, const ComplexMatrix& S, ComplexMatrix* R_io,
                         ComplexMatrix* X_out) {
  ComplexMatrix& R = *R_io;
  const Index n = S.rows();
  ComplexMatrix& X = *X_out;
  X.setZero(n, n);
  ComplexColumn x(n), w(n);
  for (Index k = n - 1; k >= 0; --k) {
    const Complex lambda = S(k, k);
    const Complex rho = R(k, k);
    const Complex lambda_bar = std::conj(lambda);
    // r = R(0:k-1, k) becomes y, the column folded into the leading k x k factor below.
    auto y = R.col(k).head(k);
    const auto t = S.col(k).head(k);
    const double abs_rho = std::abs(rho);
    if (abs_rho != 0.0) {
      // xi = |rho| / s with s = sqrt(-2 Re l) (continuous) or sqrt(1 - |l|^2) (discrete);
      // nu = rho / xi = s * rho / |rho| is computed without forming xi's reciprocal. (The
      // rotations leave R's diagonal real >= 0, so the phase is 1 in practice; it is kept so the
      // step is right for any complex rho.)
      const double s = kind == EquationKind::kContinuous
                           ? std::sqrt(-2.0 * lambda.real())
                           : std::sqrt((1.0 - std::abs(lambda)) * (1.0 + std::abs(lambda)));
      const double xi = abs_rho / s;
      const Complex phase(rho.real() / abs_rho, rho.imag() / abs_rho);
      const Complex nu = s * phase;
      const Complex nu_bar = std::conj(nu);
      X(k, k) = xi;
      auto xk = x.head(k);
      if (kind == EquationKind::kContinuous) {
        // (S1 + conj(l) I) x = -(xi t + conj(nu) r), back substitution by columns.
        xk = -(xi * t + nu_bar * y);
        for (Index j = k - 1; j >= 0; --j) {
          const Complex xj = xk(j) / (S(j, j) + lambda_bar);
          xk(j) = xj;
          ComplexAxpyMinus(xj, S.col(j).data(), xk.data(), j);
        }
        // y = r - nu x
        y -= nu * xk;
      } else {
        // (conj(l) S1 - I) x = -(conj(l) xi t + conj(nu) r).
        xk = -(lambda_bar * xi * t + nu_bar * y);
        for (Index j = k - 1; j >= 0; --j) {
          const Complex xj = xk(j) / (lambda_bar * S(j, j) - 1.0);
          xk(j) = xj;
          ComplexAxpyMinus(lambda_bar * xj, S.col(j).data(), xk.data(), j);
        }
        // w = S1 x + xi t, y = nu w - l r
        auto wk = w.head(k);
        wk.noalias() = S.topLeftCorner(k, k).triangularView<Eigen::Upper>() * xk;
        wk += xi * t;
        y = nu * wk - lambda * y;
      }
      X.col(k).head(k) = xk;
    }
    // rho == 0: the last row and column of the S-basis solution vanish (x = 0, y = r).
    // Fold y into the leading factor: [R1 y] Theta = [R1' 0], from the bottom row up.
    Complex* ycol = R.col(k).data();
    for (Index j = k - 1; j >= 0; --j) RotateToZero(R.col(j).data(), ycol, j + 1, j);
  }
}

bool HammarlingImpl(EquationKind kind, const RealSchurForm& schur, const Matrix& B, Matrix* L,
                    std::string* error) {
  if (L == nullptr) {
    SetError(error, "Hammarling: null output");
    return false;
  }
  if (!ValidateSchur(schur, error)) return false;
  const Index n = schur.T.rows();
  if (B.rows() != n) {
    SetError(error, "Hammarling: B has " + std::to_string(B.rows()) + " rows, A is " +
                        std::to_string(n) + "x" + std::to_string(n));
    return false;
  }
  if (!B.allFinite()) {
    SetError(error, "Hammarling: B has non-finite entries");
    return false;
  }

  ComplexMatrix S;
  std::vector<BlockRotation> rotations;
  ToComplexSchur(schur.T, &S, &rotations);
  for (Index i = 0; i < n; ++i) {
    const Complex lambda = S(i, i);
    if (kind == EquationKind::kContinuous && !(lambda.real() < 0.0)) {
      SetError(error,
               "Hammarling (continuous) needs a stable A (Re(lambda) < 0 for all "
               "eigenvalues); eigenvalue " +
                   FormatComplex(lambda) + " is not");
      return false;
    }
    if (kind == EquationKind::kDiscrete && !(std::abs(lambda) < 1.0)) {
      SetError(error,
               "Hammarling (discrete) needs a stable A (|lambda| < 1 for all "
               "eigenvalues); eigenvalue " +
                   FormatComplex(lambda) + " has |lambda| = " + FormatReal(std::abs(lambda)));
      return false;
    }
  }

  // R R^H = C C^H with C = W^H B = G^H U^T B: real reduction first, then G^H (which mixes rows
  // k, k+1 and creates one entry at (k+1, k)), then one column rotation per block to remove it.
  // L is positively homogeneous in B, so work with B scaled by a power of two (exact) near unit
  // size: Householder norms of U^T B then cannot overflow even where B B^T would.
  const double b_max = B.size() > 0 ? B.cwiseAbs().maxCoeff() : 0.0;
  int b_exponent = 0;
  if (b_max > 0.0) std::frexp(b_max, &b_exponent);
  const auto scale_by_exponent = [](int e) { return [e](double v) { return std::ldexp(v, e); }; };
  const Matrix B_scaled = B.unaryExpr(scale_by_exponent(-b_exponent));
  ComplexMatrix R = UpperFactorOfRows(schur.U.transpose() * B_scaled).cast<Complex>();
  for (const BlockRotation& rot : rotations) {
    const Index k = rot.k;
    R.block(k, k, 2, n - k) = (rot.G.adjoint() * R.block(k, k, 2, n - k)).eval();
    RotateToZero(R.col(k + 1).data(), R.col(k).data(), k + 2, k + 1);
  }

  ComplexMatrix X;
  HammarlingRecursion(kind, S, &R, &X);

  // Z = W X = U (G X); P = Re(Z Z^H) = [Re Z, Im Z][Re Z, Im Z]^T.
  for (const BlockRotation& rot : rotations)
    X.middleRows(rot.k, 2) = (rot.G * X.middleRows(rot.k, 2)).eval();
  Matrix M(2 * n, n);
  M.topRows(n).noalias() = (schur.U * X.real()).transpose();
  M.bottomRows(n).noalias() = (schur.U * X.imag()).transpose();
  Matrix& out = *L;
  out = Matrix::Zero(n, n);
  if (n > 0) {
    const Eigen::HouseholderQR<Matrix> qr(M);
    out = qr.matrixQR().topRows(n).triangularView<Eigen::Upper>().toDenseMatrix().transpose();
    for (Index j = 0; j < n; ++j)
      if (out(j, j) < 0.0) out.col(j) = -out.col(j);
  }
  out = out.unaryExpr(scale_by_exponent(b_exponent)).eval();
  if (!out.allFinite()) {
    SetError(error,
             "Hammarling: the factor overflowed (A is too close to the stability "
             "boundary for the size of B)");
    return false;
  }
  return true;
}

}  // namespace

bool HammarlingContinuous(const RealSchurForm& schur, const Matrix& B, Matrix* L,
                          std::string* error) {
  return HammarlingImpl(EquationKind::kContinuous, schur, B, L, error);
}

bool HammarlingDiscrete(const RealSchurForm& schur, const Matrix& B, Matrix* L,
                        std::string* error) {
  return HammarlingImpl(EquationKind::kDiscrete, schur, B, L, error);
}

}  // namespace covprop::internal
