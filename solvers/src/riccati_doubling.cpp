// Structure-preserving doubling (SDA) for the Riccati equation without cross term, in the
// regulator form X = E^T X (I + G X)^{-1} E + H of the symplectic pencil; the filter equation
// is its dual (E = At^T, G = C^T R^{-1} C, H = Qt) and H_k -> P. Continuous equations are
// first mapped to that form by a Cayley transform. docs/riccati.md#doubling.
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "covprop/core/cancel.hpp"
#include "covprop/solvers/internal/riccati.hpp"
#include "covprop/solvers/internal/symmetric_products.hpp"
#include "covprop/core/internal/symmetric.hpp"

namespace covprop::internal {

using Eigen::Index;

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();


double Rcond(const Eigen::PartialPivLU<Matrix>& lu) {
  if (lu.rows() == 0) return 1.0;
  if (lu.matrixLU().diagonal().cwiseAbs().minCoeff() == 0.0) return 0.0;
  return lu.rcond();
}

// M^{-T} b from the LU of M (Eigen's transposed solve; no second factorization).
Matrix SolveTransposed(const Eigen::PartialPivLU<Matrix>& lu, const Matrix& b) {
  Matrix x(b.rows(), b.cols());
  lu.template _solve_impl_transposed<false>(b, x);
  return x;
}

// G = L D L^T with L n x r, D r x r symmetric: the doubling's G while its rank r is small
// (G_0 = C^T R^{-1} C has rank p, and each step at most doubles it).
struct LowRank {
  Matrix L, D;
};

// L with C^T R^{-1} C = L L^T (L = C^T L_R^{-T}, R = L_R L_R^T).
Matrix MeasurementFactor(const RiccatiProblem& pr) {
  return pr.r_llt.matrixL().solve(*pr.C).transpose();
}

// The Cayley transform of the Hamiltonian [Ar, -G; -H, -Ar^T] with shift gamma > 0, with
// Ar = At^T, Ag = Ar - gamma I and Kg = Ag^T + H Ag^{-1} G:
//   E0 = I + 2 gamma Kg^{-T},  G0 = 2 gamma Kg^{-T} G Ag^{-T},  H0 = 2 gamma Kg^{-1} H Ag^{-1}.
// It maps the closed-loop eigenvalues l (Re l < 0) to (l + gamma)/(l - gamma), inside the unit
// disc. G = Lg Lg^T has rank p, so G0 = 2 gamma U V^T (U = Kg^{-T} Lg, V = Ag^{-1} Lg) is kept
// as L D L^T, L an orthonormal basis of range(V) and D = 2 gamma (L^T U)(L^T V)^T: two LUs and
// about 7 n^3 flops. False when Ag or Kg is too ill-conditioned to invert (rcond below 1e-10).
bool Cayley(const RiccatiProblem& pr, const Matrix& Hq, const Matrix& Lg, double gamma,
            Matrix* E, LowRank* G, Matrix* H, double* rcond) {
  const Index n = pr.n;
  Matrix Ag = pr.At.transpose();
  Ag.diagonal().array() -= gamma;
  const Eigen::PartialPivLU<Matrix> lu_a(Ag);
  *rcond = Rcond(lu_a);
  if (!(*rcond > 1e-10)) return false;
  // Ag^{-1} Lg (Eigen's triangular solve with no right-hand side touches element (0, 0)).
  const Matrix V = Lg.cols() == 0 ? Matrix(n, 0) : Matrix(lu_a.solve(Lg));
  Matrix Kg = Ag.transpose();
  Kg.noalias() += (Hq * V) * Lg.transpose();
  const Eigen::PartialPivLU<Matrix> lu_k(Kg);
  *rcond = std::min(*rcond, Rcond(lu_k));
  if (!(*rcond > 1e-10)) return false;
  *E = SolveTransposed(lu_k, Matrix::Identity(n, n));  // Kg^{-T}
  const Matrix U = *E * Lg;
  *E *= 2.0 * gamma;
  E->diagonal().array() += 1.0;
  const Matrix Z = SolveTransposed(lu_a, Hq).transpose();  // H Ag^{-1}
  *H = 2.0 * gamma * Matrix(lu_k.solve(Z));
  Symmetrize(H);
  if (V.cols() == 0) {  // no measurements
    G->L = Matrix(n, 0);
    G->D = Matrix(0, 0);
    return E->allFinite() && H->allFinite();
  }
  // Orthonormal basis of range(V) (rank-revealing: a rank-deficient C gives fewer columns).
  const Eigen::ColPivHouseholderQR<Matrix> qr(V);
  const Index r = qr.rank();
  G->L = Matrix(qr.householderQ()).leftCols(r);
  G->D = 2.0 * gamma * ((G->L.transpose() * U) * (G->L.transpose() * V).transpose());
  Symmetrize(&G->D);
  return E->allFinite() && G->D.allFinite() && G->L.allFinite() && H->allFinite();
}

// One doubling step with G = L D L^T (docs/riccati.md#doubling, low-rank phase): with
// S = L^T H L, M = I + D S and X = L^T H E, the Woodbury form of W^{-1} = (I + G H)^{-1} gives
//   E' = E E - (E L) M^{-1} D X,   H' = H + E^T H E - X^T M^{-1} D X,
//   G' = [L, E L] blkdiag(D, M^{-1} D) [L, E L]^T,
// about 5 n^3 + 9 r n^2 flops instead of 15 n^3. False when M is singular.
bool LowRankStep(Matrix* E, LowRank* G, Matrix* H, Matrix* Hn) {
  const Index n = E->rows(), r = G->L.cols();
  const Matrix Z = *H * *E;  // H E
  Matrix S;
  SymmetricProductAtB(*E, Z, &S);
  *Hn = *H + S;
  Matrix En = *E * *E;
  if (r == 0) {
    E->swap(En);
    return true;
  }
  const Matrix HL = *H * G->L;
  Matrix M = G->D * (G->L.transpose() * HL);
  M.diagonal().array() += 1.0;
  const Eigen::PartialPivLU<Matrix> lu(M);
  if (!(Rcond(lu) > kEps)) return false;
  const Matrix X = G->L.transpose() * Z;   // L^T H E, r x n
  const Matrix Y = lu.solve(G->D * X);     // M^{-1} D X
  SymmetricProductAtB(X, Y, &S);
  *Hn -= S;
  const Matrix EL = *E * G->L;
  En.noalias() -= EL * Y;
  Matrix Dn = Matrix::Zero(2 * r, 2 * r);
  Dn.topLeftCorner(r, r) = G->D;
  Dn.bottomRightCorner(r, r) = lu.solve(G->D);  // M^{-1} D, symmetric in exact arithmetic
  Symmetrize(&Dn);
  Matrix Ln(n, 2 * r);
  Ln << G->L, EL;
  G->L.swap(Ln);
  G->D.swap(Dn);
  E->swap(En);
  return true;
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
  const Matrix Lg = MeasurementFactor(pr);
  Matrix E, G, H;
  LowRank F;  // G while its rank is small
  if (pr.continuous) {
    // gamma about the size of the balanced Hamiltonian's eigenvalues; retried when Ag or Kg
    // is ill-conditioned (gamma close to an eigenvalue).
    double gamma = std::sqrt((pr.At.squaredNorm() + pr.G.norm() * Hq.norm()) /
                             static_cast<double>(std::max<Index>(n, 1)));
    if (!(gamma > 0.0) || !std::isfinite(gamma)) gamma = 1.0;
    bool ok = false;
    double rcond = 0.0;
    for (int attempt = 0; attempt < 6 && !ok; ++attempt) {
      ok = Cayley(pr, Hq, Lg, gamma, &E, &F, &H, &rcond);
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
    F.L = Lg;
    F.D = Matrix::Identity(Lg.cols(), Lg.cols());
    H = Hq;
  }
  // Low-rank steps while r <= n/2 (beyond, the full step is cheaper), then G is formed.
  bool low_rank = 2 * F.L.cols() <= n;
  if (!low_rank) SymmetricProductXYt(Matrix(F.L * F.D), F.L, &G);
  const Matrix I = Matrix::Identity(n, n);
  Matrix W, Y1, Y2, T, Hn;
  double previous_relative = std::numeric_limits<double>::infinity();
  for (int k = 0; k < options.max_iterations; ++k) {
    if (CancellationRequested()) {
      result.status = Status::kCancelled;
      result.message = "cancelled";
      break;
    }
    if (low_rank && 2 * F.L.cols() > n) {
      SymmetricProductXYt(Matrix(F.L * F.D), F.L, &G);
      low_rank = false;
    }
    bool regular = true;
    if (low_rank) {
      regular = LowRankStep(&E, &F, &H, &Hn);
    } else {
      W = I;
      W.noalias() += G * H;
      const Eigen::PartialPivLU<Matrix> lu(W);
      regular = Rcond(lu) > kEps;
      if (regular) {
        Y1 = lu.solve(E);  // (I + G H)^{-1} E
        Y2 = lu.solve(G);  // (I + G H)^{-1} G, symmetric: G (I + H G)^{-1}
        // E^T (H Y1) and (E Y2) E^T are symmetric: only their upper panels are formed (exactly
        // symmetric results).
        T.noalias() = H * Y1;
        Matrix S;
        SymmetricProductAtB(E, T, &S);
        Hn = H + S;
        T.noalias() = E * Y2;
        SymmetricProductXYt(T, E, &S);
        G += S;
        T.noalias() = E * Y1;
        E.swap(T);
      }
    }
    if (!regular) {
      result.status = Status::kNumericalFailure;
      result.message = "doubling broke down: I + G_k H_k is singular at step " +
                       std::to_string(k + 1);
      break;
    }
    ++result.iterations;
    const double hn = Hn.norm();
    const double change = (Hn - H).norm();
    H.swap(Hn);
    if (!std::isfinite(hn) || !E.allFinite() || (low_rank ? !F.D.allFinite() : !G.allFinite())) {
      result.status = Status::kNumericalFailure;
      result.message = "doubling diverged (a non-finite iterate at step " +
                       std::to_string(k + 1) + ")";
      break;
    }
    if (change <= tolerance * hn || hn == 0.0) {
      *P = H;
      return result;
    }
    // Quadratic phase: the error of the new H is about the square of this change (relative),
    // so once the change is below sqrt(tolerance) and fell at least with power 1.5 (not a
    // linearly converging, near-boundary case), the next step would only confirm
    // convergence: stop now (saves one full step, about 15 n^3 flops; the refinement's Newton
    // correction follows anyway). docs/riccati.md#doubling.
    const double relative = change / hn;
    if (k > 0 && relative <= std::sqrt(tolerance) &&
        relative <= std::pow(previous_relative, 1.5)) {
      *P = H;
      return result;
    }
    previous_relative = relative;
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
