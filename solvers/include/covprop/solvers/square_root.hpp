#pragma once
/// \file
/// Square-root covariance propagation: a factor S with \f$P = S S^T\f$ is propagated instead of
/// P, so P stays positive semidefinite whatever the rounding.
///
/// One step: with \f$Q_d = L L^T\f$ (L n x q),
/// \f[ M = \begin{bmatrix} (\Phi S)^T \\ L^T \end{bmatrix} = Q R \quad\Rightarrow\quad
///     M^T M = \Phi S S^T \Phi^T + L L^T = R^T R, \f]
/// so \f$S^{+} = R^T\f$ (n x n lower triangular) gives \f$P^{+} = S^{+} S^{+T}\f$ exactly in exact
/// arithmetic. The square root of \f$Q_d\f$ comes from its symmetric eigendecomposition
/// \f$Q_d = V \Lambda V^T\f$, \f$L = V \Lambda_+^{1/2}\f$ (columns of zero eigenvalues dropped),
/// which
/// works for singular \f$Q_d\f$ (a Cholesky factor would not exist).

#include "covprop/core/block_sparse.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/propagation.hpp"

namespace covprop {

/// Result of CovarianceSquareRoot().
struct SquareRootFactor {
  Matrix L;  ///< n x q with L L^T = P_+ (P with negative eigenvalues clipped to 0)
  /// Most negative eigenvalue clipped, relative to the largest |eigenvalue| (0 when none).
  double clipped_relative = 0.0;
};

/// L with L L^T = P for a symmetric positive semidefinite P (n x n). Eigenvalues below
/// n * eps * max|lambda| are treated as zero and their columns dropped (q <= n; q = 0 for P = 0).
/// Throws covprop::InputError when P is not square, not finite, not exactly symmetric, or has
/// an eigenvalue below -sqrt(eps) * max|lambda| (clearly indefinite).
SquareRootFactor CovarianceSquareRoot(const Matrix& P);

/// Prepared square-root propagator for one constant (Phi, Qd).
class SquareRootPropagator {
 public:
  /// Dense Phi (n x n) and symmetric PSD Qd; throws covprop::InputError as
  /// CovarianceSquareRoot() and for size mismatch or non-finite Phi.
  void Prepare(const Matrix& Phi, const Matrix& Qd);
  /// Block-sparse Phi (its product hook forms Phi S) and symmetric PSD Qd.
  void Prepare(const BlockSparseMatrix& Phi, const Matrix& Qd);

  /// `steps` steps on S (n x r, any r >= 0 on entry; n x n lower triangular after a step).
  /// Stops with kOverflow when S becomes non-finite (S keeps the last finite factor), with
  /// kNumericalFailure when LAPACK's QR fails.
  /// Once S is n x n (after the first step), steps allocate nothing.
  PropagationSummary Propagate(Matrix* S, long long steps = 1);

  Eigen::Index dim() const { return n_; }

 private:
  Eigen::Index n_ = 0;
  Matrix phi_;
  BlockSparseMatrix phi_block_;
  bool use_block_ = false;
  Matrix Lt_;  // L^T (q x n)
  bool ResizeQr(Eigen::Index rows);  ///< false when LAPACK rejects the workspace query
  Matrix M_, PhiS_, next_;
  Vector tau_, work_;  // dgeqrf's scalar factors and workspace (sized with M_)
  int lwork_ = 0;
};

/// One-call square-root propagation: S <- factor of Phi S S^T Phi^T + Qd, `steps` times.
PropagationSummary PropagateSquareRoot(const Matrix& Phi, const Matrix& Qd, Matrix* S,
                                       long long steps);

}  // namespace covprop
