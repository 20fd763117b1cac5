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
  /// = ComputeGain, then ApplyRankOne.
  bool Update(Matrix* P, const MeasurementRow& h, double r);
  /// The gain part: u = P h^T (n nnz(h)), s = h u + r, k = u / s (consider entries zero).
  /// False when s is not finite and > 0.
  bool ComputeGain(const Matrix& P, const MeasurementRow& h, double r);
  /// The covariance part with the last ComputeGain's u, s, k: P - k u^T - u k^T + s k k^T on
  /// the upper triangle, mirrored (n^2 / 2 entries).
  void ApplyRankOne(Matrix* P) const;
  /// s = h P h^T + r of the last call.
  double innovation_variance() const { return s_; }
  /// The gain k of the last successful call (consider entries zero), n entries.
  const Vector& gain() const { return k_; }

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

/// The gain of a full-R update with consider states zeroed: K = P H^T (H P H^T + R)^{-1}.
/// False when S has no Cholesky factor.
bool FullGain(const Matrix& P, const Matrix& H, const Matrix& R,
              const std::vector<Eigen::Index>& consider, Matrix* K);

/// The error budget's parts through the gains of the run (docs/analysis.md#error-budget-with-
/// updates): each part P_j <- (I - K H) P_j (I - K H)^T, and the part of the measurement itself
/// gets K R K^T added, so the parts keep summing to the total. The parts run in parallel
/// (TBB; each part's arithmetic is fixed, so the result does not depend on the threads).
class BudgetGainUpdater {
 public:
  /// `parts` stays owned by the caller (ErrorBudget::mutable_parts()).
  BudgetGainUpdater(std::vector<Matrix>* parts, int num_threads)
      : parts_(parts), num_threads_(num_threads) {}
  /// One scalar row h with gain k (n) and noise variance r, added to part `noise_part`.
  void Scalar(const Vector& k, const MeasurementRow& h, double r, size_t noise_part);
  /// A full-R measurement (dense H, m x n) with gain K (n x m).
  void Full(const Matrix& K, const Matrix& H, const Matrix& R, size_t noise_part);

 private:
  template <typename Body>
  void ForEachPart(const Body& body);
  std::vector<Matrix>* parts_;
  int num_threads_;
};

}  // namespace covprop::analysis_internal
