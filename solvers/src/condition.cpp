#include "covprop/solvers/internal/condition.hpp"

#include <cmath>

#include "covprop/solvers/internal/triangular.hpp"

namespace covprop::internal {

double EstimateInverseOneNorm(Eigen::Index N, const std::function<void(Vector&)>& solve,
                              const std::function<void(Vector&)>& solve_transposed,
                              int max_steps) {
  if (N == 0) return 0.0;
  Vector x = Vector::Constant(N, 1.0 / static_cast<double>(N));
  Vector y = x;
  solve(y);
  double estimate = y.lpNorm<1>();
  if (N == 1) return estimate;
  Vector sign_old = Vector::Zero(N);
  for (int step = 0; step < max_steps; ++step) {
    Vector xi = y.unaryExpr([](double v) { return v >= 0 ? 1.0 : -1.0; });
    if (step > 0 && xi == sign_old) break;  // converged: same sign pattern
    sign_old = xi;
    Vector z = xi;
    solve_transposed(z);
    Eigen::Index j = 0;
    const double zmax = z.cwiseAbs().maxCoeff(&j);
    if (step > 0 && zmax <= z.dot(x)) break;  // no ascent direction left
    x.setZero();
    x(j) = 1.0;
    y = x;
    solve(y);
    const double next = y.lpNorm<1>();
    if (next <= estimate && step > 0) break;
    estimate = std::max(estimate, next);
  }
  // Higham's alternating test vector guards against the rare bad cases of Hager's method.
  Vector alt(N);
  for (Eigen::Index i = 0; i < N; ++i)
    alt(i) = (i % 2 == 0 ? 1.0 : -1.0) * (1.0 + static_cast<double>(i) / static_cast<double>(N - 1));
  solve(alt);
  estimate = std::max(estimate, 2.0 * alt.lpNorm<1>() / (3.0 * static_cast<double>(N)));
  return estimate;
}

double EstimateSep(bool continuous, const Matrix& T) {
  const Eigen::Index n = T.rows();
  if (n == 0) return std::numeric_limits<double>::infinity();
  auto apply = [&](Vector& v, bool transposed) {
    Eigen::Map<Matrix> X(v.data(), n, n);
    if (continuous) {
      if (transposed) SolveLyapunovTriangularTransposed(T, X, false);
      else SolveLyapunovTriangular(T, X, false);
    } else {
      if (transposed) SolveSteinTriangularTransposed(T, X, false);
      else SolveSteinTriangular(T, X, false);
    }
  };
  const double inv_norm = EstimateInverseOneNorm(
      n * n, [&](Vector& v) { apply(v, false); }, [&](Vector& v) { apply(v, true); });
  return inv_norm > 0 ? 1.0 / inv_norm : std::numeric_limits<double>::infinity();
}

}  // namespace covprop::internal
