#include "covprop/solvers/square_root.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "covprop/core/validation.hpp"

namespace covprop {

SquareRootFactor CovarianceSquareRoot(const Matrix& P) {
  if (P.rows() != P.cols())
    throw std::invalid_argument("square root: matrix must be square, but it is " + SizeText(P));
  RequireFinite(P, "Qd");
  if (!IsExactlySymmetric(P))
    throw std::invalid_argument("square root: matrix is not exactly symmetric");
  SquareRootFactor out;
  const Eigen::Index n = P.rows();
  if (n == 0) return out;
  Eigen::SelfAdjointEigenSolver<Matrix> eig(P);
  if (eig.info() != Eigen::Success)
    throw std::invalid_argument("square root: eigendecomposition failed");
  const Vector& lambda = eig.eigenvalues();  // ascending
  const double scale = std::max(std::abs(lambda(0)), std::abs(lambda(n - 1)));
  if (scale == 0.0) {
    out.L.resize(n, 0);
    return out;
  }
  const double eps = std::numeric_limits<double>::epsilon();
  if (lambda(0) < -std::sqrt(eps) * scale)
    throw std::invalid_argument("square root: matrix is indefinite (eigenvalue " +
                                std::to_string(lambda(0)) + ", largest |eigenvalue| " +
                                std::to_string(scale) + ")");
  if (lambda(0) < 0) out.clipped_relative = -lambda(0) / scale;
  // Keep eigenvalues above rounding level; they carry the whole of P to ~n eps relative.
  const double tol = static_cast<double>(n) * eps * scale;
  Eigen::Index first = 0;
  while (first < n && lambda(first) <= tol) ++first;
  const Eigen::Index q = n - first;
  out.L = eig.eigenvectors().rightCols(q) * lambda.tail(q).cwiseSqrt().asDiagonal();
  return out;
}

void SquareRootPropagator::Prepare(const Matrix& Phi, const Matrix& Qd) {
  if (Phi.rows() != Phi.cols())
    throw std::invalid_argument("Phi must be square, but it is " + SizeText(Phi));
  if (Phi.rows() == 0) throw std::invalid_argument("Phi is empty (0 x 0)");
  if (Qd.rows() != Phi.rows() || Qd.cols() != Phi.cols())
    throw std::invalid_argument("Qd is " + SizeText(Qd) + " but Phi is " + SizeText(Phi));
  RequireFinite(Phi, "Phi");
  Lt_ = CovarianceSquareRoot(Qd).L.transpose();
  phi_ = Phi;
  use_block_ = false;
  n_ = Phi.rows();
}

void SquareRootPropagator::Prepare(const BlockSparseMatrix& Phi, const Matrix& Qd) {
  if (Phi.symmetric()) throw std::invalid_argument("Phi must have general storage");
  if (Phi.rows() == 0) throw std::invalid_argument("Phi is empty (0 x 0)");
  if (Qd.rows() != Phi.rows() || Qd.cols() != Phi.cols())
    throw std::invalid_argument("Qd is " + SizeText(Qd) + " but Phi is " +
                                std::to_string(Phi.rows()) + " x " + std::to_string(Phi.cols()));
  if (!Phi.AllFinite()) throw std::invalid_argument("Phi has a non-finite entry");
  Lt_ = CovarianceSquareRoot(Qd).L.transpose();
  phi_block_ = Phi;
  use_block_ = true;
  n_ = Phi.rows();
}

PropagationSummary SquareRootPropagator::Propagate(Matrix* S, long long steps) {
  if (n_ == 0) throw std::invalid_argument("SquareRootPropagator: Prepare() was not called");
  if (!S) throw std::invalid_argument("SquareRootPropagator: S must not be null");
  if (S->rows() != n_)
    throw std::invalid_argument("S is " + SizeText(*S) + " but Phi is " + std::to_string(n_) +
                                " x " + std::to_string(n_));
  if (steps < 0) throw std::invalid_argument("steps must be >= 0, got " + std::to_string(steps));
  RequireFinite(*S, "S0");
  PropagationSummary summary;
  summary.method = "square-root";
  const auto start = std::chrono::steady_clock::now();
  const Eigen::Index q = Lt_.rows();
  long long done = 0;
  for (; done < steps; ++done) {
    if (use_block_) {
      phi_block_.Multiply(*S, &PhiS_);
    } else {
      PhiS_.noalias() = phi_ * (*S);
    }
    // M = [ (Phi S)^T ; L^T ], (r + q) x n; M^T M = Phi S S^T Phi^T + Qd.
    const Eigen::Index r = PhiS_.cols();
    M_.resize(r + q, n_);
    M_.topRows(r) = PhiS_.transpose();
    M_.bottomRows(q) = Lt_;
    Eigen::HouseholderQR<Eigen::Ref<Matrix>> qr(M_);  // in place: R in the upper triangle
    Matrix next = Matrix::Zero(n_, n_);
    const Eigen::Index k = std::min(r + q, n_);
    // S+ = R^T (n x n lower triangular; rows of R beyond r + q are zero).
    next.leftCols(k) = M_.topRows(k).triangularView<Eigen::Upper>().transpose();
    if (!next.allFinite()) {
      summary.status = PropagationStatus::kOverflow;
      summary.message = "S became non-finite at step " + std::to_string(done + 1) + " of " +
                        std::to_string(steps) + " (Phi is unstable or S0/Qd too large)";
      break;
    }
    S->swap(next);
  }
  summary.steps = done;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary.seconds_per_step = done > 0 ? summary.seconds / static_cast<double>(done) : 0.0;
  return summary;
}

PropagationSummary PropagateSquareRoot(const Matrix& Phi, const Matrix& Qd, Matrix* S,
                                       long long steps) {
  SquareRootPropagator prop;
  prop.Prepare(Phi, Qd);
  return prop.Propagate(S, steps);
}

}  // namespace covprop
