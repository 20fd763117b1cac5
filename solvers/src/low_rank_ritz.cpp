/// \file
/// Penzl's shift heuristic (covprop/solvers/internal/penzl_shifts.hpp): the Arnoldi and
/// projected Ritz values — the only Eigen eigen-decompositions of the low-rank solvers — and
/// the min-max selection, shared by LR-ADI (low_rank_shifts.cpp) and RADI
/// (low_rank_riccati_shifts.cpp).

#include "covprop/solvers/internal/penzl_shifts.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

namespace covprop::internal::penzl {

std::vector<Complex> ArnoldiRitz(const std::function<Vector(const Vector&)>& op,
                                 const Vector& start, int steps, double settle) {
  const Eigen::Index n = start.size();
  steps = static_cast<int>(std::min<Eigen::Index>(steps, n));
  std::vector<Complex> ritz;
  if (steps <= 0) return ritz;
  Matrix V(n, steps + 1);
  Matrix H = Matrix::Zero(steps + 1, steps);
  V.col(0) = start / start.norm();
  int k = 0;
  double last_top = std::numeric_limits<double>::quiet_NaN();
  int settled_steps = 0;
  for (; k < steps; ++k) {
    Vector w = op(V.col(k));
    if (!w.allFinite()) break;
    const double wnorm = w.norm();
    for (int pass = 0; pass < 2; ++pass) {  // classical Gram-Schmidt, twice
      const Vector h = V.leftCols(k + 1).transpose() * w;
      w.noalias() -= V.leftCols(k + 1) * h;
      H.col(k).head(k + 1) += h;
    }
    const double beta = w.norm();
    H(k + 1, k) = beta;
    if (beta <= 1e-12 * std::max(wnorm, 1e-300)) {
      ++k;
      break;  // invariant subspace found: the Ritz values are eigenvalues
    }
    V.col(k + 1) = w / beta;
    if (settle > 0.0 && k + 1 >= 6) {
      // The largest |Ritz value| of the (k+1)-step Hessenberg matrix (a k x k eigenproblem,
      // negligible beside an operator application).
      Eigen::EigenSolver<Matrix> es(H.topLeftCorner(k + 1, k + 1), false);
      const double top = es.info() == Eigen::Success ? es.eigenvalues().cwiseAbs().maxCoeff()
                                                     : std::numeric_limits<double>::quiet_NaN();
      const bool still = std::abs(top - last_top) <= settle * top;
      settled_steps = still ? settled_steps + 1 : 0;
      last_top = top;
      if (settled_steps >= 2) {
        ++k;
        break;
      }
    }
  }
  if (k == 0) return ritz;
  Eigen::EigenSolver<Matrix> es(H.topLeftCorner(k, k), false);
  if (es.info() != Eigen::Success) return ritz;
  for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i) ritz.push_back(es.eigenvalues()(i));
  return ritz;
}

std::vector<Complex> ProjectedRitz(const SparseMatrix& A, const SparseMatrix* E, const Matrix& Y) {
  std::vector<Complex> ritz;
  if (Y.cols() == 0) return ritz;
  Eigen::ColPivHouseholderQR<Matrix> qr(Y);
  const Eigen::Index r = qr.rank();
  if (r == 0) return ritz;
  const Matrix Q = (qr.householderQ() * Matrix::Identity(Y.rows(), r));
  const Matrix Ah = Q.transpose() * (A * Q);
  Matrix Eh = E ? Matrix(Q.transpose() * (*E * Q)) : Matrix::Identity(r, r);
  Eigen::GeneralizedEigenSolver<Matrix> ges(Ah, Eh, false);
  if (ges.info() != Eigen::Success) return ritz;
  for (Eigen::Index i = 0; i < r; ++i) {
    const Complex a = ges.alphas()(i);
    const double b = ges.betas()(i);
    if (b != 0.0 && std::isfinite(std::abs(a / b))) ritz.push_back(a / b);
  }
  return ritz;
}

double AdiRational(Complex t, const std::vector<Complex>& shifts) {
  double v = 1.0;
  for (const Complex& p : shifts) {
    v *= std::abs(t - p) / std::abs(t + std::conj(p));
    if (p.imag() != 0.0) v *= std::abs(t - std::conj(p)) / std::abs(t + p);
  }
  return v;
}

std::vector<Complex> PenzlSelect(const std::vector<Complex>& candidates, int count) {
  std::vector<Complex> chosen;
  if (candidates.empty()) return chosen;
  double best = std::numeric_limits<double>::infinity();
  Complex first = candidates[0];
  for (const Complex& p : candidates) {
    double worst = 0.0;
    for (const Complex& t : candidates) worst = std::max(worst, AdiRational(t, {p}));
    if (worst < best) best = worst, first = p;
  }
  chosen.push_back(first);
  int used = first.imag() != 0.0 ? 2 : 1;
  while (used < count) {
    double worst = -1.0;
    Complex next = candidates[0];
    for (const Complex& t : candidates) {
      const double v = AdiRational(t, chosen);
      if (v > worst) worst = v, next = t;
    }
    if (worst <= 0.0) break;  // every candidate already a shift
    chosen.push_back(next);
    used += next.imag() != 0.0 ? 2 : 1;
  }
  return chosen;
}

}  // namespace covprop::internal::penzl
