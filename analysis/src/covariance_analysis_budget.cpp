/// \file
/// BudgetGainUpdater and FullGain (covariance_analysis_update.hpp): the error budget's parts
/// through the gains of an aided run (docs/analysis.md#error-budget-with-updates).

#include <Eigen/Cholesky>
#include <tbb/parallel_for.h>

#include "covariance_analysis_update.hpp"
#include "covprop/core/internal/symmetric.hpp"
#include "covprop/core/internal/threads.hpp"

namespace covprop::analysis_internal {

using Index = Eigen::Index;

bool FullGain(const Matrix& P, const Matrix& H, const Matrix& R,
              const std::vector<Index>& consider, Matrix* K) {
  const Matrix U = P * H.transpose();
  Matrix S = H * U + R;
  Symmetrize(&S);
  const Eigen::LLT<Matrix> llt(S);
  if (llt.info() != Eigen::Success) return false;
  *K = llt.solve(U.transpose()).transpose();
  for (const Index i : consider) K->row(i).setZero();
  return true;
}

template <typename Body>
void BudgetGainUpdater::ForEachPart(const Body& body) {
  std::vector<Matrix>& parts = *parts_;
  internal::WithThreads(num_threads_, [&] {
    tbb::parallel_for(size_t{0}, parts.size(), [&](size_t j) { body(j, &parts[j]); });
  });
}

void BudgetGainUpdater::Scalar(const Vector& k, const MeasurementRow& h, double r,
                               size_t noise_part) {
  ForEachPart([&](size_t j, Matrix* part) {
    Matrix& p = *part;
    const Index n = p.rows();
    // u = P_j h^T over the columns h touches, s = h u (+ r for the measurement's own part):
    // (I - k h) P_j (I - k h)^T (+ r k k^T) = P_j - k u^T - u k^T + s k k^T.
    Vector u = Vector::Zero(n);
    for (size_t t = 0; t < h.columns.size(); ++t)
      u.noalias() += h.coefficients[t] * p.col(h.columns[t]);
    double s = j == noise_part ? r : 0.0;
    for (size_t t = 0; t < h.columns.size(); ++t) s += h.coefficients[t] * u(h.columns[t]);
    for (Index c = 0; c < n; ++c) {
      const double kc = k(c), uc = u(c), skc = s * kc;
      for (Index i = 0; i <= c; ++i) {
        const double v = p(i, c) + (k(i) * skc - (k(i) * uc + u(i) * kc));
        p(i, c) = v;
        p(c, i) = v;
      }
    }
  });
}

void BudgetGainUpdater::Full(const Matrix& K, const Matrix& H, const Matrix& R,
                             size_t noise_part) {
  ForEachPart([&](size_t j, Matrix* part) {
    Matrix& p = *part;
    // P_j - K U^T - U K^T + K (H U (+ R)) K^T with U = P_j H^T: the Joseph form for any K.
    const Matrix U = p * H.transpose();
    Matrix S = H * U;
    if (j == noise_part) S += R;
    const Matrix KS = K * S;
    p.noalias() -= K * U.transpose();
    p.noalias() -= U * K.transpose();
    p.noalias() += KS * K.transpose();
    Symmetrize(&p);
  });
}

}  // namespace covprop::analysis_internal
