// Structure-preserving doubling (SDA) for the Riccati equation without cross term, in the
// regulator form X = E^T X (I + G X)^{-1} E + H of the symplectic pencil; the filter equation
// is its dual (E = At^T, G = C^T R^{-1} C, H = Qt) and H_k -> P. Continuous equations are
// first mapped to that form by a Cayley transform. docs/riccati.md#doubling.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "covprop/core/cancel.hpp"
#include "covprop/solvers/internal/riccati.hpp"
#include "covprop/solvers/internal/symmetric_products.hpp"

namespace covprop::internal {

using Eigen::Index;

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

void Symmetrize(Matrix* m) { *m = (0.5 * (*m + m->transpose())).eval(); }

double Rcond(const Eigen::PartialPivLU<Matrix>& lu) {
  if (lu.rows() == 0) return 1.0;
  if (lu.matrixLU().diagonal().cwiseAbs().minCoeff() == 0.0) return 0.0;
  return lu.rcond();
}

// The Cayley transform of the Hamiltonian [Ar, -G; -H, -Ar^T] with shift gamma > 0, with
// Ar = At^T, Ag = Ar - gamma I and Kg = Ag^T + H Ag^{-1} G:
//   E0 = I + 2 gamma Kg^{-T},  G0 = 2 gamma Kg^{-T} G Ag^{-T},  H0 = 2 gamma Kg^{-1} H Ag^{-1}.
// It maps the closed-loop eigenvalues l (Re l < 0) to (l + gamma)/(l - gamma), inside the unit
// disc. False when Ag or Kg is too ill-conditioned to invert (rcond below 1e-10).
bool Cayley(const RiccatiProblem& pr, const Matrix& Hq, double gamma, Matrix* E, Matrix* G,
            Matrix* H, double* rcond) {
  const Index n = pr.n;
  const Matrix I = Matrix::Identity(n, n);
  const Matrix Ag = pr.At.transpose() - gamma * I;
  const Eigen::PartialPivLU<Matrix> lu_a(Ag);
  *rcond = Rcond(lu_a);
  if (!(*rcond > 1e-10)) return false;
  const Matrix X1 = lu_a.solve(pr.G);  // Ag^{-1} G
  Matrix Kg = Ag.transpose();
  Kg.noalias() += Hq * X1;
  const Eigen::PartialPivLU<Matrix> lu_k(Kg);
  *rcond = std::min(*rcond, Rcond(lu_k));
  if (!(*rcond > 1e-10)) return false;
  const Eigen::PartialPivLU<Matrix> lu_kt(Kg.transpose()), lu_at(Ag.transpose());
  *E = I + 2.0 * gamma * Matrix(lu_kt.solve(I));
  *G = 2.0 * gamma * Matrix(lu_kt.solve(Matrix(X1.transpose())));
  const Matrix Z = lu_at.solve(Hq).transpose();  // H Ag^{-1}
  *H = 2.0 * gamma * Matrix(lu_k.solve(Z));
  Symmetrize(G);
  Symmetrize(H);
  return E->allFinite() && G->allFinite() && H->allFinite();
}

}  // namespace

double DoublingRegularization(const RiccatiProblem& pr) {
  const double q = pr.Qt.norm(), g = pr.G.norm();
  return 1e-8 * (q > 0.0 ? q : g > 0.0 ? pr.scale * pr.scale / g : 1.0);
}

MethodResult SolveDoubling(const RiccatiProblem& pr, const RiccatiOptions& options,
                           double tolerance, Matrix* P, double regularization) {
  MethodResult result;
  const Index n = pr.n;
  if (!pr.r_definite) {
    result.status = Status::kNotApplicable;
    result.message = "doubling needs a positive definite R (use schur for a singular R)";
    return result;
  }
  Matrix Hq = pr.Qt;
  if (regularization > 0.0) Hq.diagonal().array() += regularization;
  Matrix E, G, H;
  if (pr.continuous) {
    // gamma about the size of the balanced Hamiltonian's eigenvalues; retried when Ag or Kg
    // is ill-conditioned (gamma close to an eigenvalue).
    double gamma = std::sqrt((pr.At.squaredNorm() + pr.G.norm() * Hq.norm()) /
                             static_cast<double>(std::max<Index>(n, 1)));
    if (!(gamma > 0.0) || !std::isfinite(gamma)) gamma = 1.0;
    bool ok = false;
    double rcond = 0.0;
    for (int attempt = 0; attempt < 6 && !ok; ++attempt) {
      ok = Cayley(pr, Hq, gamma, &E, &G, &H, &rcond);
      if (!ok) gamma *= attempt % 2 ? 0.37 : 2.9;
    }
    if (!ok) {
      result.status = Status::kNumericalFailure;
      result.message = "doubling: no Cayley shift with well-conditioned A - gamma I and K_gamma";
      return result;
    }
    if (rcond < 1e-6)
      result.warnings.push_back("doubling: the Cayley transform is ill-conditioned (rcond " +
                                std::to_string(rcond) + ")");
  } else {
    E = pr.At.transpose();
    G = pr.G;
    H = Hq;
  }
  const Matrix I = Matrix::Identity(n, n);
  Matrix W, Y1, Y2, T;
  for (int k = 0; k < options.max_iterations; ++k) {
    if (CancellationRequested()) {
      result.status = Status::kCancelled;
      result.message = "cancelled";
      break;
    }
    W = I;
    W.noalias() += G * H;
    const Eigen::PartialPivLU<Matrix> lu(W);
    if (!(Rcond(lu) > kEps)) {
      result.status = Status::kNumericalFailure;
      result.message = "doubling broke down: I + G_k H_k is singular at step " +
                       std::to_string(k + 1);
      break;
    }
    Y1 = lu.solve(E);  // (I + G H)^{-1} E
    Y2 = lu.solve(G);  // (I + G H)^{-1} G, symmetric: G (I + H G)^{-1}
    // E^T (H Y1) and (E Y2) E^T are symmetric: only their upper panels are formed (exactly
    // symmetric results).
    T.noalias() = H * Y1;
    Matrix S;
    SymmetricProductAtB(E, T, &S);
    Matrix Hn = H + S;
    T.noalias() = E * Y2;
    SymmetricProductXYt(T, E, &S);
    G += S;
    T.noalias() = E * Y1;
    E.swap(T);
    ++result.iterations;
    const double hn = Hn.norm();
    const double change = (Hn - H).norm();
    H.swap(Hn);
    if (!std::isfinite(hn) || !E.allFinite() || !G.allFinite()) {
      result.status = Status::kNumericalFailure;
      result.message = "doubling diverged (a non-finite iterate at step " +
                       std::to_string(k + 1) + ")";
      break;
    }
    if (change <= tolerance * hn || hn == 0.0) {
      *P = H;
      return result;
    }
  }
  if (result.status == Status::kSuccess) {
    result.status = Status::kNotConverged;
    result.message = "doubling did not converge in " + std::to_string(options.max_iterations) +
                     " iterations";
  }
  *P = H;
  return result;
}

}  // namespace covprop::internal
