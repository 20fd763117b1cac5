#pragma once
// Shared generators and property checks for the covprop test suite.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

#include "covprop/core/types.hpp"
#include "test_paths.hpp"

namespace covprop::test {

/// Deterministic standard-normal matrix.
inline Matrix RandomNormal(Eigen::Index rows, Eigen::Index cols, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix M(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) M(i, j) = normal(rng);
  return M;
}

/// Stable continuous-time F: a scaled random matrix (complex pairs included) shifted so that
/// max Re(l) = -0.5 whatever the draw.
inline Matrix RandomStableContinuous(Eigen::Index n, unsigned seed) {
  Matrix F = RandomNormal(n, n, seed) / std::sqrt(static_cast<double>(n));
  const double max_re = n ? F.eigenvalues().real().maxCoeff() : 0.0;
  F.diagonal().array() -= max_re + 0.5;
  return F;
}

/// Stable discrete-time A: spectral radius about `radius` (< 1).
inline Matrix RandomStableDiscrete(Eigen::Index n, unsigned seed, double radius = 0.8) {
  Matrix A = RandomNormal(n, n, seed) / std::sqrt(static_cast<double>(n));
  const double rho = A.eigenvalues().cwiseAbs().maxCoeff();
  return A * (radius / std::max(rho, 1e-300));
}

/// Symmetric positive semidefinite Q = B B^T with B n x m, exactly symmetric (a blocked BLAS
/// product B B^T need not be bitwise symmetric, and covprop treats such a Q as non-symmetric).
inline Matrix RandomPsd(Eigen::Index n, Eigen::Index m, unsigned seed) {
  const Matrix B = RandomNormal(n, m, seed);
  const Matrix Q = B * B.transpose();
  return 0.5 * (Q + Q.transpose());
}

/// Smallest eigenvalue of the symmetric part, relative to the largest magnitude.
inline double RelativeMinEigenvalue(const Matrix& P) {
  const Matrix S = 0.5 * (P + P.transpose());
  Eigen::SelfAdjointEigenSolver<Matrix> es(S, Eigen::EigenvaluesOnly);
  const double scale = es.eigenvalues().cwiseAbs().maxCoeff();
  return scale > 0 ? es.eigenvalues().minCoeff() / scale : 0.0;
}

/// ||P - P^T||_F / ||P||_F.
inline double RelativeAsymmetry(const Matrix& P) {
  const double nrm = P.norm();
  return nrm > 0 ? (P - P.transpose()).norm() / nrm : 0.0;
}

}  // namespace covprop::test
