/// \file
/// ScalarJosephUpdater (covariance_analysis_update.hpp): the Joseph form for one sparse row as
/// rank-one updates (docs/analysis.md#measurement-updates).

#include "covariance_analysis_update.hpp"

#include <Eigen/Cholesky>
#include <cmath>

#include "covprop/core/internal/symmetric.hpp"

namespace covprop::analysis_internal {

bool ScalarJosephUpdater::Update(Matrix* P, const MeasurementRow& h, double r) {
  if (!ComputeGain(*P, h, r)) return false;
  ApplyRankOne(P);
  return true;
}

bool ScalarJosephUpdater::ComputeGain(const Matrix& p, const MeasurementRow& h, double r) {
  const Eigen::Index n = p.rows();
  u_.setZero(n);
  // u = P h^T: only the columns h touches (P is symmetric, so column j is row j).
  for (size_t t = 0; t < h.columns.size(); ++t) u_.noalias() += h.coefficients[t] * p.col(h.columns[t]);
  double s = r;
  for (size_t t = 0; t < h.columns.size(); ++t) s += h.coefficients[t] * u_(h.columns[t]);
  s_ = s;
  if (!(s > 0) || !std::isfinite(s)) return false;
  k_ = u_ / s;
  for (const Eigen::Index i : consider_) k_(i) = 0.0;  // Schmidt-Kalman: not estimated
  return true;
}

void ScalarJosephUpdater::ApplyRankOne(Matrix* P) const {
  Matrix& p = *P;
  const Eigen::Index n = p.rows();
  const double s = s_;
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
}

bool ConsiderJosephUpdate(Matrix* P, const Matrix& H, const Matrix& R,
                          const std::vector<Eigen::Index>& consider) {
  Matrix& p = *P;
  const Matrix U = p * H.transpose();
  Matrix S = H * U + R;
  Symmetrize(&S);
  const Eigen::LLT<Matrix> llt(S);
  if (llt.info() != Eigen::Success) return false;
  Matrix K = llt.solve(U.transpose()).transpose();
  for (const Eigen::Index i : consider) K.row(i).setZero();
  const Matrix KS = K * S;
  p.noalias() -= K * U.transpose();
  p.noalias() -= U * K.transpose();
  p.noalias() += KS * K.transpose();
  Symmetrize(&p);
  return p.allFinite();
}

}  // namespace covprop::analysis_internal
