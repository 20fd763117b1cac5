#pragma once
/// \file
/// The covariance half of a Kalman filter's cycle, as a small backend API:
///   predict  \f$P \leftarrow \Phi P \Phi^T + Q_d\f$ (block-sparse kernel, allocation-free once
///            prepared), on dense or block-sparse P;
///   update   Joseph form \f$P \leftarrow (I - K H) P (I - K H)^T + K R K^T\f$ with
///            \f$K = P H^T S^{-1}\f$, \f$S = H P H^T + R\f$ (Cholesky of S).
/// The Joseph form is valid for any gain and keeps P symmetric positive semidefinite to rounding,
/// which is why covariance analysis uses it. docs/propagation.md has a worked example.
///
/// \code
///   covprop::Predictor predictor;
///   predictor.Prepare(Phi, Qd);                // detects the block structure of Phi
///   covprop::JosephUpdater updater;
///   for (int k = 0; k < steps; ++k) {
///     predictor.Predict(&P);                   // no allocation
///     if (k % 100 == 99) {
///       const covprop::UpdateSummary u = updater.Update(&P, H, R);
///       if (u.status != covprop::Status::kSuccess) throw std::runtime_error(u.message);
///     }
///   }
/// \endcode

#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "covprop/core/block_sparse.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/block_propagation.hpp"

namespace covprop {

/// Settings of Predictor::Prepare().
struct PredictorOptions {
  /// Partition of the states (sizes >= 0, summing to n); empty: DetectPartition(Phi) (dense
  /// overload only).
  std::vector<Eigen::Index> block_sizes;
  BlockPropagatorOptions kernel;  ///< kernel settings (block size, TBB)

  /// False (and a one-line reason naming the field in *error, if not null) for a negative
  /// block size or invalid kernel options ("kernel.max_block must be >= 1, ...").
  bool IsValid(std::string* error) const;
};

/// Prepared predict step for one constant (Phi, Qd).
class Predictor {
 public:
  /// Dense Phi and Qd (Qd exactly symmetric). Throws covprop::InputError for sizes,
  /// non-finite entries, an asymmetric Qd, invalid options ("PredictorOptions: ...") or
  /// block_sizes not summing to n.
  void Prepare(const Matrix& Phi, const Matrix& Qd, const PredictorOptions& options = {});
  /// Block-sparse Phi (general) and Qd (symmetric or general, upper blocks used); throws as
  /// BlockPropagator::Prepare().
  void Prepare(const BlockSparseMatrix& Phi, const BlockSparseMatrix& Qd,
               const BlockPropagatorOptions& options = {});

  /// \f$P \leftarrow \Phi P \Phi^T + Q_d\f$ in place on a symmetric P (upper blocks read, full
  /// symmetric result). Throws covprop::InputError when not prepared or P is the wrong size.
  /// Returns Status::kOverflow when the result is not finite (P then holds the previous value),
  /// Status::kSuccess otherwise.
  [[nodiscard]] Status Predict(Matrix* P);
  /// The same on a symmetric block-sparse P on the prepared partition (pattern extended once).
  [[nodiscard]] Status Predict(BlockSparseMatrix* P);

  const BlockPropagator& kernel() const { return kernel_; }
  Eigen::Index dim() const { return kernel_.dim(); }

 private:
  BlockPropagator kernel_;
};

/// One-off predict on dense matrices (prepares a Predictor each call: allocates); the status as
/// Predictor::Predict's.
[[nodiscard]] Status Predict(const Matrix& Phi, const Matrix& Qd, Matrix* P);

/// What a Joseph-form update did: kSuccess, or kNotPositiveDefinite (S = H P H^T + R has no
/// Cholesky factor; P is then unchanged).
struct UpdateSummary {
  Status status = Status::kSuccess;
  std::string message;   ///< why it failed (one line; empty on success)
  double seconds = 0.0;  ///< time of the update, s (argument checks excluded)
  std::vector<std::string> warnings;  ///< none so far; for the uniform vocabulary
};

/// Joseph-form update with its workspace (sized on first use for (n, m); no allocation on
/// later calls of the same sizes).
class JosephUpdater {
 public:
  /// P (n x n, symmetric), H (m x n), R (m x m, symmetric positive semidefinite; S must be
  /// positive definite). Throws covprop::InputError for dimension mismatches or non-finite
  /// entries. On success P is replaced by the exactly symmetric Joseph-form result.
  UpdateSummary Update(Matrix* P, const Matrix& H, const Matrix& R);
  /// The gain K = P H^T S^{-1} (n x m) of the last successful update.
  const Matrix& gain() const { return K_; }
  /// The innovation covariance S = H P H^T + R of the last update attempt.
  const Matrix& innovation_covariance() const { return S_; }

 private:
  Matrix K_, S_, PHt_, A_, AP_, KR_, Pn_;
  Eigen::LLT<Matrix> llt_;
};

/// One-off Joseph update (allocates); K, if given, receives the gain.
UpdateSummary JosephUpdate(Matrix* P, const Matrix& H, const Matrix& R, Matrix* K = nullptr);

}  // namespace covprop
