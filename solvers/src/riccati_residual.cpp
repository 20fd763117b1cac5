// Riccati residuals (the contract residual in double, the standard-form residual of the Newton
// steps, the original residual in double-double for refinement), the gain and the filtered
// covariance. docs/riccati.md#residuals.
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <string>

#include "covprop/core/error.hpp"
#include "covprop/core/extended_precision.hpp"
#include "covprop/core/internal/validation.hpp"
#include "covprop/solvers/internal/riccati.hpp"
#include "covprop/core/internal/symmetric.hpp"

namespace covprop {

using Eigen::Index;

namespace {

// exactly symmetric: (m + m^T)/2 rounds the same either way round.

// A matrix in double-double: value = hi + lo to about 106 bits.
struct Dd {
  Matrix hi, lo;
};

Dd Product(const Matrix& X, const Matrix& Y) {
  Dd d;
  ProductExtended(X, Y, &d.hi, &d.lo);
  return d;
}

// (X.hi + X.lo) Y: the high part exactly, the low part (already ~2^-53 relative) in double.
Dd Product(const Dd& X, const Matrix& Y) {
  Dd d = Product(X.hi, Y);
  d.lo.noalias() += X.lo * Y;
  return d;
}

Dd Transposed(const Dd& X) { return {X.hi.transpose(), X.lo.transpose()}; }

// acc += s x elementwise with TwoSum (s = +-1, exact scaling).
void Add(Dd* acc, const Matrix& x, double s) {
  double* h = acc->hi.data();
  double* l = acc->lo.data();
  const double* v = x.data();
  for (Index k = 0; k < x.size(); ++k) {
    const double a = h[k], b = s * v[k];
    const double t = a + b, bv = t - a;
    l[k] += (a - (t - bv)) + (b - bv);
    h[k] = t;
  }
}

void Add(Dd* acc, const Dd& x, double s) {
  Add(acc, x.hi, s);
  acc->lo += s * x.lo;
}

Dd Zero(Index rows, Index cols) { return {Matrix::Zero(rows, cols), Matrix::Zero(rows, cols)}; }

Matrix Round(const Dd& d) { return d.hi + d.lo; }

// Solves with the symmetric p x p matrix M (Cholesky, or LU when M is not positive definite).
struct SymmetricSolve {
  explicit SymmetricSolve(const Matrix& M) : llt(M) {
    definite = llt.info() == Eigen::Success;
    if (!definite) lu.compute(M);
  }
  Matrix solve(const Matrix& B) const { return definite ? Matrix(llt.solve(B)) : Matrix(lu.solve(B)); }
  Eigen::LLT<Matrix> llt;
  Eigen::PartialPivLU<Matrix> lu;
  bool definite = false;
};

// The gain term W M^{-1} W^T in double-double for W in double-double and M = Md (the rounded
// value) + its low part: Y = M^{-1} W^T from one solve plus one correction whose residual
// W^T - M Y0 is formed in double-double, then W Y.
Dd GainTerm(const Dd& W, const Dd& M, const SymmetricSolve& solver) {
  const Matrix Y0 = solver.solve(Round(W).transpose());
  Dd r = Transposed(W);
  Add(&r, Product(M, Y0), -1.0);
  const Matrix Y1 = solver.solve(Round(r));
  Dd gain = Product(W.hi, Y0);
  gain.lo.noalias() += W.hi * Y1;
  gain.lo.noalias() += W.lo * Y0;
  return gain;
}

void RequireSize(const Matrix& m, Index rows, Index cols, const char* name) {
  if (m.rows() != rows || m.cols() != cols)
    throw InputError(std::string(name) + " must be " + std::to_string(rows) + " x " +
                     std::to_string(cols) + " (it is " + SizeText(m) + ")");
}

// Shared checks of the public helpers: A, P n x n; C p x n; R p x p; S n x p; E n x n; finite.
void CheckHelperInput(const Matrix& A, const Matrix& C, const Matrix& R, const Matrix& P,
                      const Matrix* S, const Matrix* E) {
  const Index n = A.rows(), p = C.rows();
  RequireSize(A, n, n, "A");
  RequireSize(C, p, n, "C");
  RequireSize(R, p, p, "R");
  RequireSize(P, n, n, "P");
  if (S) RequireSize(*S, n, p, "S");
  if (E) RequireSize(*E, n, n, "E");
  RequireFinite(A, "A");
  RequireFinite(C, "C");
  RequireFinite(R, "R");
  RequireFinite(P, "P");
  if (S) RequireFinite(*S, "S");
  if (E) RequireFinite(*E, "E");
}

}  // namespace

namespace internal {

void RiccatiProblem::MapToStandard(Matrix* M) const {
  if (!E) return;
  const Matrix X = e_lu.solve(*M);
  *M = e_lu.solve(X.transpose()).transpose();
}

std::string FormatEigenvalue(std::complex<double> z) {
  auto num = [](double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return std::string(buf);
  };
  if (z.imag() == 0.0) return num(z.real());
  return num(z.real()) + (z.imag() < 0 ? "-" : "+") + num(std::abs(z.imag())) + "i";
}

bool ClosedLoop(const RiccatiProblem& pr, const Matrix& P, Matrix* K, Matrix* Ac) {
  const Matrix& C = *pr.C;
  bool definite = true;
  if (pr.continuous) {
    Matrix W = P * C.transpose();
    W += pr.Ss;
    *K = pr.r_llt.solve(W.transpose()).transpose();
  } else {
    const Matrix X = pr.As * P;
    Matrix W = X * C.transpose();
    W += pr.Ss;
    Matrix M = C * P * C.transpose() + *pr.R;
    Symmetrize(&M);
    const SymmetricSolve solver(M);
    definite = solver.definite;
    *K = solver.solve(W.transpose()).transpose();
  }
  *Ac = pr.As;
  Ac->noalias() -= *K * C;
  return definite;
}

Matrix StandardResidual(const RiccatiProblem& pr, const Matrix& P, const Matrix& K,
                        double* term_norms) {
  const Matrix& C = *pr.C;
  const Matrix X = pr.As * P;
  Matrix gain;
  Matrix res;
  double norms = 0.0;
  if (pr.continuous) {
    Matrix W = P * C.transpose();
    W += pr.Ss;
    gain.noalias() = K * W.transpose();
    Symmetrize(&gain);
    res = X + X.transpose() + pr.Qs - gain;
    norms = 2.0 * X.norm();
  } else {
    Matrix T = X * pr.As.transpose();
    Symmetrize(&T);
    Matrix W = X * C.transpose();
    W += pr.Ss;
    gain.noalias() = K * W.transpose();
    Symmetrize(&gain);
    res = T - P + pr.Qs - gain;
    norms = T.norm() + P.norm();
  }
  Symmetrize(&res);
  if (term_norms) *term_norms = norms + gain.norm() + pr.Qs.norm();
  return res;
}

Matrix ExtendedResidual(const RiccatiProblem& pr, const Matrix& P, double* term_norms) {
  const Matrix& A = *pr.A;
  const Matrix& C = *pr.C;
  const Index n = pr.n, p = pr.p;
  const Matrix Ct = C.transpose();
  Dd res = Zero(n, n);
  Add(&res, *pr.Q, 1.0);
  double norms = pr.Q->norm();
  const Dd AP = Product(A, P);
  Dd W, M;
  if (pr.continuous) {
    // A P E^T + E P A^T (the second is the transpose of the first for a symmetric P).
    const Dd X = pr.E ? Product(AP, Matrix(pr.E->transpose())) : AP;
    Add(&res, X, 1.0);
    Add(&res, Transposed(X), 1.0);
    norms += 2.0 * X.hi.norm();
    W = pr.E ? Product(Product(*pr.E, P), Ct) : Product(P, Ct);
    M = Zero(p, p);
    Add(&M, *pr.R, 1.0);
  } else {
    const Dd T = Product(AP, Matrix(A.transpose()));
    Add(&res, T, 1.0);
    norms += T.hi.norm();
    if (pr.E) {
      const Dd T2 = Product(Product(*pr.E, P), Matrix(pr.E->transpose()));
      Add(&res, T2, -1.0);
      norms += T2.hi.norm();
    } else {
      Add(&res, P, -1.0);
      norms += P.norm();
    }
    W = Product(AP, Ct);
    M = Product(Product(C, P), Ct);
    Add(&M, *pr.R, 1.0);
  }
  if (pr.S) Add(&W, *pr.S, 1.0);
  Matrix Md = Round(M);
  Symmetrize(&Md);
  const SymmetricSolve solver(Md);
  const Dd gain = GainTerm(W, M, solver);
  Add(&res, gain, -1.0);
  if (term_norms) *term_norms = norms + gain.hi.norm();
  Matrix r = Round(res);
  Symmetrize(&r);
  return r;
}

}  // namespace internal

double RiccatiRelativeResidual(EquationKind kind, const Matrix& A, const Matrix& C,
                               const Matrix& Q, const Matrix& R, const Matrix& P,
                               const Matrix* S, const Matrix* E) {
  CheckHelperInput(A, C, R, P, S, E);
  RequireSize(Q, A.rows(), A.rows(), "Q");
  RequireFinite(Q, "Q");
  double numerator = 0.0, denominator = 0.0;
  internal::ContractResidual(kind == EquationKind::kContinuous, A, C, Q, R, P, S, E, &numerator,
                             &denominator);
  return denominator > 0 ? numerator / denominator : numerator;
}

namespace internal {

void ContractResidual(bool continuous, const Matrix& A, const Matrix& C, const Matrix& Q,
                      const Matrix& R, const Matrix& P, const Matrix* S, const Matrix* E,
                      double* numerator, double* denominator) {
  const EquationKind kind = continuous ? EquationKind::kContinuous : EquationKind::kDiscrete;
  const Matrix Ct = C.transpose();
  const Matrix AP = A * P;
  Matrix W;
  Matrix M;
  Matrix lyap;  // the linear terms
  double norms = 0.0;
  if (kind == EquationKind::kContinuous) {
    const Matrix X = E ? Matrix(AP * E->transpose()) : AP;
    lyap = X + X.transpose();
    norms = 2.0 * X.norm();
    W = E ? Matrix(*E * P * Ct) : Matrix(P * Ct);
    M = R;
  } else {
    const Matrix T = AP * A.transpose();
    const Matrix T2 = E ? Matrix(*E * P * E->transpose()) : P;
    lyap = T - T2;
    norms = T.norm() + T2.norm();
    W = AP * Ct;
    M = C * P * Ct + R;
  }
  if (S) W += *S;
  const Matrix gain = W * Eigen::PartialPivLU<Matrix>(M).solve(W.transpose());
  const Matrix res = lyap + Q - gain;
  *numerator = res.norm();
  *denominator = norms + gain.norm() + Q.norm();
}

}  // namespace internal

Matrix RiccatiGain(EquationKind kind, const Matrix& A, const Matrix& C, const Matrix& R,
                   const Matrix& P, const Matrix* S, const Matrix* E) {
  CheckHelperInput(A, C, R, P, S, E);
  const Matrix Ct = C.transpose();
  Matrix W, M;
  if (kind == EquationKind::kContinuous) {
    W = E ? Matrix(*E * P * Ct) : Matrix(P * Ct);
    M = R;
  } else {
    W = A * P * Ct;
    M = C * P * Ct + R;
  }
  if (S) W += *S;
  Matrix K = Eigen::PartialPivLU<Matrix>(M).solve(W.transpose()).transpose();
  if (E) K = Eigen::PartialPivLU<Matrix>(*E).solve(K);
  return K;
}

Matrix FilteredCovariance(const Matrix& C, const Matrix& R, const Matrix& P) {
  const Index n = P.rows(), p = C.rows();
  RequireSize(P, n, n, "P");
  RequireSize(C, p, n, "C");
  RequireSize(R, p, p, "R");
  RequireFinite(C, "C");
  RequireFinite(R, "R");
  RequireFinite(P, "P");
  const Matrix CP = C * P;
  Matrix M = CP * C.transpose() + R;
  Symmetrize(&M);
  const Eigen::LLT<Matrix> llt(M);
  if (llt.info() != Eigen::Success)
    throw InputError("C P C' + R is not positive definite: no filtered covariance");
  const Matrix V = llt.matrixL().solve(CP);  // M = L L^T: P C^T M^{-1} C P = V^T V
  Matrix Pf = P;
  Pf.noalias() -= V.transpose() * V;
  Symmetrize(&Pf);
  return Pf;
}

}  // namespace covprop
