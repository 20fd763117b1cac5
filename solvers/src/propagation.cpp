#include "covprop/solvers/propagation.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "covprop/core/validation.hpp"

namespace covprop {

const char* ToString(PropagationStatus status) {
  switch (status) {
    case PropagationStatus::kSuccess:
      return "success";
    case PropagationStatus::kOverflow:
      return "overflow";
  }
  return "unknown";
}

PropagationSummary Propagate(const Matrix& Phi, const Matrix& Qd, Matrix* P, long long steps) {
  if (!P) throw std::invalid_argument("Propagate: P must not be null");
  if (Phi.rows() != Phi.cols())
    throw std::invalid_argument("Phi must be square, but it is " + SizeText(Phi));
  if (Phi.rows() == 0) throw std::invalid_argument("Phi is empty (0 x 0)");
  if (Qd.rows() != Phi.rows() || Qd.cols() != Phi.cols())
    throw std::invalid_argument("Qd is " + SizeText(Qd) + " but Phi is " + SizeText(Phi));
  if (P->rows() != Phi.rows() || P->cols() != Phi.cols())
    throw std::invalid_argument("P0 is " + SizeText(*P) + " but Phi is " + SizeText(Phi));
  if (steps < 0) throw std::invalid_argument("steps must be >= 0, got " + std::to_string(steps));
  RequireFinite(Phi, "Phi");
  RequireFinite(Qd, "Qd");
  RequireFinite(*P, "P0");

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
    t.noalias() = Phi * p;
    next = Qd;
    next.noalias() += t * Phi.transpose();
    if (summary.symmetric) {
      // Average the triangles: exact symmetry whatever the blocked product rounded.
      for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = j + 1; i < n; ++i) {
          const double v = 0.5 * (next(i, j) + next(j, i));
          next(i, j) = v;
          next(j, i) = v;
        }
    }
    if (!next.allFinite()) {
      summary.status = PropagationStatus::kOverflow;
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

}  // namespace covprop
