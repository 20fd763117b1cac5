// Definitions of tests/test_support.hpp (one translation unit for the whole suite).
#include "test_support.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>

namespace covprop::test {

Matrix RandomNormal(Eigen::Index rows, Eigen::Index cols, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix M(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) M(i, j) = normal(rng);
  return M;
}

Matrix RandomStableContinuous(Eigen::Index n, unsigned seed) {
  Matrix F = RandomNormal(n, n, seed) / std::sqrt(static_cast<double>(n));
  const double max_re = n ? F.eigenvalues().real().maxCoeff() : 0.0;
  F.diagonal().array() -= max_re + 0.5;
  return F;
}

Matrix RandomStableDiscrete(Eigen::Index n, unsigned seed, double radius) {
  Matrix A = RandomNormal(n, n, seed) / std::sqrt(static_cast<double>(n));
  const double rho = A.eigenvalues().cwiseAbs().maxCoeff();
  return A * (radius / std::max(rho, 1e-300));
}

Matrix RandomPsd(Eigen::Index n, Eigen::Index m, unsigned seed) {
  const Matrix B = RandomNormal(n, m, seed);
  const Matrix Q = B * B.transpose();
  return 0.5 * (Q + Q.transpose());
}

double RelativeMinEigenvalue(const Matrix& P) {
  const Matrix S = 0.5 * (P + P.transpose());
  Eigen::SelfAdjointEigenSolver<Matrix> es(S, Eigen::EigenvaluesOnly);
  const double scale = es.eigenvalues().cwiseAbs().maxCoeff();
  return scale > 0 ? es.eigenvalues().minCoeff() / scale : 0.0;
}

double RelativeAsymmetry(const Matrix& P) {
  const double nrm = P.norm();
  return nrm > 0 ? (P - P.transpose()).norm() / nrm : 0.0;
}

}  // namespace covprop::test
