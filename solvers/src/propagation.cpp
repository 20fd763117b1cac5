#include "covprop/solvers/propagation.hpp"
#include "covprop/core/error.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "covprop/core/block_sparse.hpp"
#include "covprop/core/cancel.hpp"
#include "covprop/core/internal/symmetric.hpp"
#include "covprop/core/internal/threads.hpp"
#include "covprop/core/internal/validation.hpp"
#include "covprop/solvers/block_propagation.hpp"

namespace covprop {

const char* ToString(PropagationMethod method) {
  switch (method) {
    case PropagationMethod::kAuto:
      return "auto";
    case PropagationMethod::kDense:
      return "dense";
    case PropagationMethod::kBlockSparse:
      return "block-sparse";
    case PropagationMethod::kDiagonalTail:
      return "diagonal-tail";
    case PropagationMethod::kSquareRoot:
      return "square-root";
  }
  return "unknown";
}

namespace {
constexpr PropagationMethod kAllMethods[] = {
    PropagationMethod::kAuto, PropagationMethod::kDense, PropagationMethod::kBlockSparse,
    PropagationMethod::kDiagonalTail, PropagationMethod::kSquareRoot};
}  // namespace

bool FromString(const std::string& text, PropagationMethod* method) {
  for (PropagationMethod m : kAllMethods)
    if (text == ToString(m)) {
      if (method) *method = m;
      return true;
    }
  return false;
}

std::vector<std::string> PropagationMethodNames() {
  std::vector<std::string> names;
  for (PropagationMethod m : kAllMethods) names.emplace_back(ToString(m));
  return names;
}

bool PropagationOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (method != PropagationMethod::kAuto && method != PropagationMethod::kDense &&
      method != PropagationMethod::kBlockSparse)
    return fail(std::string("method must be auto, dense or block-sparse, got ") +
                ToString(method) + " (a kernel that is reported, not requested)");
  for (size_t b = 0; b < block_sizes.size(); ++b)
    if (block_sizes[b] < 0)
      return fail("block_sizes[" + std::to_string(b) + "] is negative (" +
                  std::to_string(block_sizes[b]) + ")");
  return internal::ValidThreadCount(num_threads, error);
}

void RequirePropagationInputs(const Matrix& Phi, const Matrix& Qd, const Matrix* P,
                              long long steps) {
  if (!P) throw InputError("Propagate: P must not be null");
  if (Phi.rows() != Phi.cols())
    throw InputError("Phi must be square, but it is " + SizeText(Phi));
  if (Phi.rows() == 0) throw InputError("Phi is empty (0 x 0)");
  if (Qd.rows() != Phi.rows() || Qd.cols() != Phi.cols())
    throw InputError("Qd is " + SizeText(Qd) + " but Phi is " + SizeText(Phi));
  if (P->rows() != Phi.rows() || P->cols() != Phi.cols())
    throw InputError("P0 is " + SizeText(*P) + " but Phi is " + SizeText(Phi));
  if (steps < 0) throw InputError("steps must be >= 0, got " + std::to_string(steps));
  RequireFinite(Phi, "Phi");
  RequireFinite(Qd, "Qd");
  RequireFinite(*P, "P0");
}

namespace {

PropagationSummary PropagateDense(const Matrix& Phi, const Matrix& Qd, Matrix* P,
                                  long long steps,
                                  const CancellationToken& cancel = {}) {
  RequirePropagationInputs(Phi, Qd, P, steps);

  PropagationSummary summary;
  summary.symmetric = IsExactlySymmetric(Qd) && IsExactlySymmetric(*P);
  if (!summary.symmetric)
    summary.warnings.push_back("P0 or Qd is not symmetric: the recursion is applied as given and "
                               "P is not symmetric");

  const auto start = std::chrono::steady_clock::now();
  const Eigen::Index n = Phi.rows();
  Matrix& p = *P;
  Matrix t(n, n), next(n, n);  // the only buffers; nothing is allocated in the loop
  long long done = 0;
  for (; done < steps; ++done) {
    if ((done & 1023) == 0 && cancel.IsCancelled()) {
      summary.status = Status::kCancelled;
      summary.message = "cancelled after " + std::to_string(done) + " of " +
                        std::to_string(steps) + " steps";
      break;
    }
    t.noalias() = Phi * p;
    next = Qd;
    next.noalias() += t * Phi.transpose();
    // Average the triangles: exact symmetry whatever the blocked product rounded.
    if (summary.symmetric) Symmetrize(&next);
    if (!next.allFinite()) {
      summary.status = Status::kOverflow;
      summary.message = "P became non-finite at step " + std::to_string(done + 1) + " of " +
                        std::to_string(steps) + " (Phi is unstable or P0/Qd too large)";
      break;
    }
    p.swap(next);
  }
  summary.steps = done;
  summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary.seconds_per_step = done > 0 ? summary.seconds / static_cast<double>(done) : 0.0;
  // Scaled by the largest entry so that huge (finite) P gives no spurious overflow.
  const double scale = p.cwiseAbs().maxCoeff();
  if (scale > 0) {
    const Matrix s = p / scale;
    summary.relative_asymmetry = (s - s.transpose()).norm() / s.norm();
  }
  return summary;
}

}  // namespace

PropagationSummary Propagate(const Matrix& Phi, const Matrix& Qd, Matrix* P, long long steps) {
  return Propagate(Phi, Qd, P, steps, PropagationOptions{});
}

PropagationSummary Propagate(const Matrix& Phi, const Matrix& Qd, Matrix* P, long long steps,
                             const PropagationOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("PropagationOptions: " + why);
  if (options.method == PropagationMethod::kDense)
    return PropagateDense(Phi, Qd, P, steps, options.cancel);
  // The dense path validates everything; reuse its checks by running it for zero steps.
  PropagationSummary check = PropagateDense(Phi, Qd, P, 0);
  if (!options.block_sizes.empty()) {
    Eigen::Index total = 0;
    for (Eigen::Index s : options.block_sizes) total += s;
    if (total != Phi.rows())
      throw InputError("block_sizes sum to " + std::to_string(total) +
                                  " but Phi is " + SizeText(Phi));
  }
  if (!check.symmetric) {
    if (options.method == PropagationMethod::kBlockSparse)
      throw InputError("the block-sparse kernel needs an exactly symmetric P0 and Qd");
    return PropagateDense(Phi, Qd, P, steps, options.cancel);
  }
  const BlockPartition part = options.block_sizes.empty() ? DetectPartition(Phi)
                                                          : BlockPartition(options.block_sizes);
  BlockPropagatorOptions kernel_options;
  kernel_options.num_threads = options.num_threads;
  kernel_options.cancel = options.cancel;
  BlockPropagator kernel(
      BlockSparseMatrix::FromDense(Phi, part),
      BlockSparseMatrix::FromDense(Qd, part, BlockSparseMatrix::Storage::kSymmetricUpper),
      kernel_options);
  const double dense_flops = 4.0 * static_cast<double>(Phi.rows()) *
                             static_cast<double>(Phi.rows()) * static_cast<double>(Phi.rows());
  if (options.method == PropagationMethod::kAuto && kernel.FlopsPerStep() > 0.5 * dense_flops)
    return PropagateDense(Phi, Qd, P, steps, options.cancel);
  return kernel.Propagate(P, steps);
}

}  // namespace covprop
