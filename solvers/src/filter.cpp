#include "covprop/solvers/filter.hpp"

#include <stdexcept>
#include <string>

#include "covprop/core/validation.hpp"

namespace covprop {

void Predictor::Prepare(const Matrix& Phi, const Matrix& Qd, const PredictorOptions& options) {
  if (Phi.rows() != Phi.cols())
    throw std::invalid_argument("Phi must be square, but it is " + SizeText(Phi));
  if (Phi.rows() == 0) throw std::invalid_argument("Phi is empty (0 x 0)");
  if (Qd.rows() != Phi.rows() || Qd.cols() != Phi.cols())
    throw std::invalid_argument("Qd is " + SizeText(Qd) + " but Phi is " + SizeText(Phi));
  RequireFinite(Phi, "Phi");
  RequireFinite(Qd, "Qd");
  if (!IsExactlySymmetric(Qd)) throw std::invalid_argument("Qd is not exactly symmetric");
  BlockPartition part;
  if (options.block_sizes.empty()) {
    part = DetectPartition(Phi);
  } else {
    part = BlockPartition(options.block_sizes);
    if (part.dim() != Phi.rows())
      throw std::invalid_argument("block_sizes " + part.ToString() + " sum to " +
                                  std::to_string(part.dim()) + " but Phi is " + SizeText(Phi));
  }
  kernel_.Prepare(
      BlockSparseMatrix::FromDense(Phi, part),
      BlockSparseMatrix::FromDense(Qd, part, BlockSparseMatrix::Storage::kSymmetricUpper),
      options.kernel);
}

void Predictor::Prepare(const BlockSparseMatrix& Phi, const BlockSparseMatrix& Qd,
                        const BlockPropagatorOptions& options) {
  kernel_.Prepare(Phi, Qd, options);
}

void Predictor::Predict(Matrix* P) {
  const PropagationSummary s = kernel_.Propagate(P, 1);
  if (s.status != PropagationStatus::kSuccess) throw std::overflow_error("Predict: " + s.message);
}

void Predictor::Predict(BlockSparseMatrix* P) {
  const PropagationSummary s = kernel_.Propagate(P, 1);
  if (s.status != PropagationStatus::kSuccess) throw std::overflow_error("Predict: " + s.message);
}

void Predict(const Matrix& Phi, const Matrix& Qd, Matrix* P) {
  if (!P) throw std::invalid_argument("Predict: P must not be null");
  Predictor predictor;
  predictor.Prepare(Phi, Qd);
  predictor.Predict(P);
}

const char* ToString(UpdateStatus status) {
  switch (status) {
    case UpdateStatus::kSuccess:
      return "success";
    case UpdateStatus::kNotPositiveDefinite:
      return "not-positive-definite";
  }
  return "unknown";
}

UpdateResult JosephUpdater::Update(Matrix* P, const Matrix& H, const Matrix& R) {
  if (!P) throw std::invalid_argument("JosephUpdate: P must not be null");
  const Eigen::Index n = P->rows();
  if (P->cols() != n || n == 0)
    throw std::invalid_argument("JosephUpdate: P must be square and non-empty, but it is " +
                                SizeText(*P));
  if (H.cols() != n)
    throw std::invalid_argument("JosephUpdate: H is " + SizeText(H) + " but P is " + SizeText(*P) +
                                " (H needs " + std::to_string(n) + " columns)");
  const Eigen::Index m = H.rows();
  if (m == 0) throw std::invalid_argument("JosephUpdate: H has no rows");
  if (R.rows() != m || R.cols() != m)
    throw std::invalid_argument("JosephUpdate: R is " + SizeText(R) + " but H has " +
                                std::to_string(m) + " rows");
  RequireFinite(*P, "P");
  RequireFinite(H, "H");
  RequireFinite(R, "R");

  // S = H P H^T + R, symmetrized (its Cholesky factor reads one triangle only anyway).
  PHt_.noalias() = (*P) * H.transpose();
  S_ = R;
  S_.noalias() += H * PHt_;
  S_ = (0.5 * (S_ + S_.transpose())).eval();
  llt_.compute(S_);
  if (llt_.info() != Eigen::Success) {
    UpdateResult r;
    r.status = UpdateStatus::kNotPositiveDefinite;
    r.message = "innovation covariance S = H P H' + R (" + std::to_string(m) + " x " +
                std::to_string(m) + ") is not positive definite";
    return r;
  }
  // K = P H^T S^{-1}: solve S K^T = H P (S symmetric).
  K_ = llt_.solve(PHt_.transpose()).transpose();
  // A = I - K H;  P <- A P A^T + K R K^T.
  A_.noalias() = -K_ * H;
  A_.diagonal().array() += 1.0;
  AP_.noalias() = A_ * (*P);
  Pn_.noalias() = AP_ * A_.transpose();
  KR_.noalias() = K_ * R;
  Pn_.noalias() += KR_ * K_.transpose();
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j + 1; i < n; ++i) {
      const double v = 0.5 * (Pn_(i, j) + Pn_(j, i));
      Pn_(i, j) = v;
      Pn_(j, i) = v;
    }
  P->swap(Pn_);
  return UpdateResult{};
}

UpdateResult JosephUpdate(Matrix* P, const Matrix& H, const Matrix& R, Matrix* K) {
  JosephUpdater updater;
  UpdateResult r = updater.Update(P, H, R);
  if (K && r.status == UpdateStatus::kSuccess) *K = updater.gain();
  return r;
}

}  // namespace covprop
