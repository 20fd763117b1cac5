#include "covprop/solvers/square_root.hpp"
#include "covprop/core/error.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "covprop/core/internal/validation.hpp"

extern "C" {
// LAPACK: QR factorization (Householder, blocked).
void dgeqrf_(const int* m, const int* n, double* a, const int* lda, double* tau, double* work,
             const int* lwork, int* info);
}

namespace covprop {

SquareRootFactor CovarianceSquareRoot(const Matrix& P) {
  if (P.rows() != P.cols())
    throw InputError("square root: matrix must be square, but it is " + SizeText(P));
  RequireFinite(P, "Qd");
  if (!IsExactlySymmetric(P))
    throw InputError("square root: matrix is not exactly symmetric");
  SquareRootFactor out;
  const Eigen::Index n = P.rows();
  if (n == 0) return out;
  Eigen::SelfAdjointEigenSolver<Matrix> eig(P);
  if (eig.info() != Eigen::Success)
    throw InputError("square root: eigendecomposition failed");
  const Vector& lambda = eig.eigenvalues();  // ascending
  const double scale = std::max(std::abs(lambda(0)), std::abs(lambda(n - 1)));
  if (scale == 0.0) {
    out.L.resize(n, 0);
    return out;
  }
  const double eps = std::numeric_limits<double>::epsilon();
  if (lambda(0) < -std::sqrt(eps) * scale)
    throw InputError("square root: matrix is indefinite (eigenvalue " +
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
    throw InputError("Phi must be square, but it is " + SizeText(Phi));
  if (Phi.rows() == 0) throw InputError("Phi is empty (0 x 0)");
  if (Qd.rows() != Phi.rows() || Qd.cols() != Phi.cols())
    throw InputError("Qd is " + SizeText(Qd) + " but Phi is " + SizeText(Phi));
  RequireFinite(Phi, "Phi");
  Lt_ = CovarianceSquareRoot(Qd).L.transpose();
  phi_ = Phi;
  use_block_ = false;
  n_ = Phi.rows();
}

void SquareRootPropagator::Prepare(const BlockSparseMatrix& Phi, const Matrix& Qd) {
  if (Phi.symmetric()) throw InputError("Phi must have general storage");
  if (Phi.rows() == 0) throw InputError("Phi is empty (0 x 0)");
  if (Qd.rows() != Phi.rows() || Qd.cols() != Phi.cols())
    throw InputError("Qd is " + SizeText(Qd) + " but Phi is " +
                                std::to_string(Phi.rows()) + " x " + std::to_string(Phi.cols()));
  if (!Phi.AllFinite()) throw InputError("Phi has a non-finite entry");
  Lt_ = CovarianceSquareRoot(Qd).L.transpose();
  phi_block_ = Phi;
  use_block_ = true;
  n_ = Phi.rows();
}

bool SquareRootPropagator::ResizeQr(Eigen::Index rows) {
  M_.resize(rows, n_);
  tau_.resize(std::max<Eigen::Index>(1, std::min(rows, n_)));
  const int m = static_cast<int>(rows), nn = static_cast<int>(n_), lda = std::max(1, m);
  int lwork = -1, info = 0;
  double query = 0.0;
  dgeqrf_(&m, &nn, M_.data(), &lda, tau_.data(), &query, &lwork, &info);
  if (info != 0) return false;
  lwork_ = std::max(1, static_cast<int>(query));
  work_.resize(lwork_);
  return true;
}

PropagationSummary SquareRootPropagator::Propagate(Matrix* S, long long steps) {
  if (n_ == 0) throw InputError("SquareRootPropagator: Prepare() was not called");
  if (!S) throw InputError("SquareRootPropagator: S must not be null");
  if (S->rows() != n_)
    throw InputError("S is " + SizeText(*S) + " but Phi is " + std::to_string(n_) +
                                " x " + std::to_string(n_));
  if (steps < 0) throw InputError("steps must be >= 0, got " + std::to_string(steps));
  RequireFinite(*S, "S0");
  PropagationSummary summary;
  summary.method = PropagationMethod::kSquareRoot;
  const auto start = std::chrono::steady_clock::now();
  const Eigen::Index q = Lt_.rows();
  long long done = 0;
  for (; done < steps; ++done) {
    if (use_block_) {
      phi_block_.Multiply(*S, &PhiS_);
    } else {
      PhiS_.noalias() = phi_ * (*S);
    }
    // M = [ (Phi S)^T ; L^T ], (r + q) x n; M^T M = Phi S S^T Phi^T + Qd. After the first step
    // r = n, so M, the QR's storage and the output keep their sizes: no allocation.
    const Eigen::Index r = PhiS_.cols();
    if ((M_.rows() != r + q || M_.cols() != n_) && !ResizeQr(r + q)) {
      summary.status = Status::kNumericalFailure;
      summary.message = "LAPACK dgeqrf rejected its workspace query at step " +
                        std::to_string(done + 1);
      break;
    }
    M_.topRows(r) = PhiS_.transpose();
    M_.bottomRows(q) = Lt_;
    // LAPACK's blocked Householder QR with the workspace sized once (Eigen's blocked QR would
    // allocate its block reflectors on every call).
    {
      const int m = static_cast<int>(M_.rows()), nn = static_cast<int>(n_), lda = m;
      int info = 0;
      dgeqrf_(&m, &nn, M_.data(), &lda, tau_.data(), work_.data(), &lwork_, &info);
      if (info != 0) {
        summary.status = Status::kNumericalFailure;
        summary.message = "LAPACK dgeqrf failed (info " + std::to_string(info) + ") at step " +
                          std::to_string(done + 1);
        break;
      }
    }
    if (next_.rows() != n_ || next_.cols() != n_) next_.resize(n_, n_);
    next_.setZero();
    const Eigen::Index k = std::min(r + q, n_);
    // S+ = R^T (n x n lower triangular; rows of R beyond r + q are zero).
    next_.leftCols(k) = M_.topRows(k).triangularView<Eigen::Upper>().transpose();
    if (!next_.allFinite()) {
      summary.status = Status::kOverflow;
      summary.message = "S became non-finite at step " + std::to_string(done + 1) + " of " +
                        std::to_string(steps) + " (Phi is unstable or S0/Qd too large)";
      break;
    }
    S->swap(next_);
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
