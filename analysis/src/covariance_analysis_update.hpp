#pragma once
/// \file
/// The scalar Joseph update on a sparse measurement row, used by AnalyzeCovariance for the
/// measurements with a diagonal R (docs/analysis.md#measurement-updates has the derivation).
/// Private to analysis/src.

#include <utility>
#include <vector>

#include "covprop/core/types.hpp"
#include "covprop/models/measurements.hpp"

namespace covprop::analysis_internal {

/// P <- (I - k h) P (I - k h)^T + k r k^T with k = P h^T / s, s = h P h^T + r, for one sparse
/// row h: u = P h^T costs n nnz(h), the update P - k u^T - u k^T + s k k^T one pass over the
/// upper triangle (n^2 / 2), mirrored, so P stays exactly symmetric. Consider states
/// (Schmidt-Kalman) get k_i = 0; the expression holds for any k. Allocation-free after the
/// first call for a given n.
class ScalarJosephUpdater {
 public:
  /// The consider states (indices < n), whose gain entries are zero in every later update.
  void SetConsider(std::vector<Eigen::Index> consider) { consider_ = std::move(consider); }
  /// False (P unchanged) when s is not finite and > 0; true after the update.
  bool Update(Matrix* P, const MeasurementRow& h, double r);
  /// s = h P h^T + r of the last call.
  double innovation_variance() const { return s_; }

 private:
  Vector u_, k_;
  double s_ = 0.0;
  std::vector<Eigen::Index> consider_;
};

/// The Joseph update of a measurement with a full R when some states are consider states:
/// U = P H^T, S = H U + R, K = U S^{-1} with the consider rows zeroed, then
/// P <- P - K U^T - U K^T + K S K^T (= (I - K H) P (I - K H)^T + K R K^T for any K), n^2 m.
/// False when S has no Cholesky factor (P unchanged) or the result is not finite.
bool ConsiderJosephUpdate(Matrix* P, const Matrix& H, const Matrix& R,
                          const std::vector<Eigen::Index>& consider);

}  // namespace covprop::analysis_internal
