#pragma once
/// \file
/// The scalar Joseph update on a sparse measurement row, used by AnalyzeCovariance for the
/// measurements with a diagonal R (docs/analysis.md#measurement-updates has the derivation).
/// Private to analysis/src.

#include "covprop/core/types.hpp"
#include "covprop/models/measurements.hpp"

namespace covprop::analysis_internal {

/// P <- (I - k h) P (I - k h)^T + k r k^T with k = P h^T / s, s = h P h^T + r, for one sparse
/// row h: u = P h^T costs n nnz(h), the update P - k u^T - u k^T + s k k^T one pass over the
/// upper triangle (n^2 / 2), mirrored, so P stays exactly symmetric. Allocation-free after
/// the first call for a given n.
class ScalarJosephUpdater {
 public:
  /// False (P unchanged) when s is not finite and > 0; true after the update.
  bool Update(Matrix* P, const MeasurementRow& h, double r);
  /// s = h P h^T + r of the last call.
  double innovation_variance() const { return s_; }

 private:
  Vector u_, k_;
  double s_ = 0.0;
};

}  // namespace covprop::analysis_internal
