#include "covprop/solvers/filter.hpp"
#include "covprop/core/error.hpp"

#include <chrono>
#include <stdexcept>
#include <string>

#include "covprop/core/internal/symmetric.hpp"
#include "covprop/core/internal/validation.hpp"

namespace covprop {

bool PredictorOptions::IsValid(std::string* error) const {
  for (size_t b = 0; b < block_sizes.size(); ++b)
    if (block_sizes[b] < 0) {
      if (error)
        *error = "block_sizes[" + std::to_string(b) + "] is negative (" +
                 std::to_string(block_sizes[b]) + ")";
      return false;
    }
  std::string why;
  if (!kernel.IsValid(&why)) {
    if (error) *error = "kernel." + why;
    return false;
  }
  return true;
}

void Predictor::Prepare(const Matrix& Phi, const Matrix& Qd, const PredictorOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("PredictorOptions: " + why);
  if (Phi.rows() != Phi.cols())
    throw InputError("Phi must be square, but it is " + SizeText(Phi));
  if (Phi.rows() == 0) throw InputError("Phi is empty (0 x 0)");
  if (Qd.rows() != Phi.rows() || Qd.cols() != Phi.cols())
    throw InputError("Qd is " + SizeText(Qd) + " but Phi is " + SizeText(Phi));
  RequireFinite(Phi, "Phi");
  RequireFinite(Qd, "Qd");
  if (!IsExactlySymmetric(Qd)) throw InputError("Qd is not exactly symmetric");
  BlockPartition part;
  if (options.block_sizes.empty()) {
    part = DetectPartition(Phi);
  } else {
    part = BlockPartition(options.block_sizes);
    if (part.dim() != Phi.rows())
      throw InputError("block_sizes " + part.ToString() + " sum to " +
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

Status Predictor::Predict(Matrix* P) { return kernel_.Propagate(P, 1).status; }

Status Predictor::Predict(BlockSparseMatrix* P) { return kernel_.Propagate(P, 1).status; }

Status Predict(const Matrix& Phi, const Matrix& Qd, Matrix* P) {
  if (!P) throw InputError("Predict: P must not be null");
  Predictor predictor;
  predictor.Prepare(Phi, Qd);
  return predictor.Predict(P);
}

UpdateSummary JosephUpdater::Update(Matrix* P, const Matrix& H, const Matrix& R) {
  if (!P) throw InputError("JosephUpdate: P must not be null");
  const Eigen::Index n = P->rows();
  if (P->cols() != n || n == 0)
    throw InputError("JosephUpdate: P must be square and non-empty, but it is " +
                                SizeText(*P));
  if (H.cols() != n)
    throw InputError("JosephUpdate: H is " + SizeText(H) + " but P is " + SizeText(*P) +
                                " (H needs " + std::to_string(n) + " columns)");
  const Eigen::Index m = H.rows();
  if (m == 0) throw InputError("JosephUpdate: H has no rows");
  if (R.rows() != m || R.cols() != m)
    throw InputError("JosephUpdate: R is " + SizeText(R) + " but H has " +
                                std::to_string(m) + " rows");
  RequireFinite(*P, "P");
  RequireFinite(H, "H");
  RequireFinite(R, "R");

  const auto start = std::chrono::steady_clock::now();
  const auto elapsed = [&start] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  // S = H P H^T + R, symmetrized (its Cholesky factor reads one triangle only anyway).
  PHt_.noalias() = (*P) * H.transpose();
  S_ = R;
  S_.noalias() += H * PHt_;
  Symmetrize(&S_);
  llt_.compute(S_);
  if (llt_.info() != Eigen::Success) {
    UpdateSummary r;
    r.status = Status::kNotPositiveDefinite;
    r.message = "innovation covariance S = H P H' + R (" + std::to_string(m) + " x " +
                std::to_string(m) + ") is not positive definite";
    r.seconds = elapsed();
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
  Symmetrize(&Pn_);
  P->swap(Pn_);
  UpdateSummary done;
  done.seconds = elapsed();
  return done;
}

UpdateSummary JosephUpdate(Matrix* P, const Matrix& H, const Matrix& R, Matrix* K) {
  JosephUpdater updater;
  UpdateSummary r = updater.Update(P, H, R);
  if (K && r.status == Status::kSuccess) *K = updater.gain();
  return r;
}

}  // namespace covprop
