/// \file
/// ScalarJosephUpdater (covariance_analysis_update.hpp): the Joseph form for one sparse row as
/// rank-one updates (docs/analysis.md#measurement-updates).

#include "covariance_analysis_update.hpp"

#include <cmath>

namespace covprop::analysis_internal {

bool ScalarJosephUpdater::Update(Matrix* P, const MeasurementRow& h, double r) {
  Matrix& p = *P;
  const Eigen::Index n = p.rows();
  u_.setZero(n);
  // u = P h^T: only the columns h touches (P is symmetric, so column j is row j).
  for (size_t t = 0; t < h.columns.size(); ++t) u_.noalias() += h.coefficients[t] * p.col(h.columns[t]);
  double s = r;
  for (size_t t = 0; t < h.columns.size(); ++t) s += h.coefficients[t] * u_(h.columns[t]);
  s_ = s;
  if (!(s > 0) || !std::isfinite(s)) return false;
  k_ = u_ / s;
  // (I - k h) P (I - k h)^T + r k k^T = P - k u^T - u k^T + (h P h^T + r) k k^T, for any k;
  // the upper triangle, mirrored.
  for (Eigen::Index j = 0; j < n; ++j) {
    const double kj = k_(j), uj = u_(j), skj = s * kj;
    for (Eigen::Index i = 0; i <= j; ++i) {
      const double v = p(i, j) + (k_(i) * skj - (k_(i) * uj + u_(i) * kj));
      p(i, j) = v;
      p(j, i) = v;
    }
  }
  return true;
}

}  // namespace covprop::analysis_internal
