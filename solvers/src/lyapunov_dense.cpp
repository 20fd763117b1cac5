// The dense solve paths of LyapunovSolver: one call per method on the standard-form equation
// (Bartels-Stewart, Hammarling, Smith/doubling, sign function, block-triangular), and the
// transformation of Q to standard form for the generalized equation.
#include "covprop/solvers/lyapunov.hpp"

#include <Eigen/Eigenvalues>
#include <limits>
#include <string>
#include <vector>

#include "covprop/solvers/block_triangular.hpp"
#include "covprop/solvers/internal/bartels_stewart.hpp"
#include "covprop/solvers/internal/hammarling.hpp"
#include "covprop/solvers/internal/iterative.hpp"
#include "covprop/solvers/internal/lyapunov_impl.hpp"
#include "covprop/solvers/internal/schur.hpp"

namespace covprop {

using internal::lyapunov::Num;

Matrix LyapunovSolver::Impl::TransformQ(const ConstMatrixRef& Q) const {
  if (!generalized) return Q;
  const Matrix X = e_lu.solve(Q);                                   // E^{-1} Q
  return e_lu.solve(X.transpose()).transpose();                     // (E^{-1} (E^{-1} Q)^T)^T
}

Status LyapunovSolver::Impl::SolveCore(LyapunovMethod method, const ConstMatrixRef& Qhat,
                                            bool symmetric, Matrix* P, int* iterations,
                                            std::vector<std::string>* warnings,
                                            std::string* message) {
  *iterations = 0;
  const double tol = options.tolerance;
  switch (method) {
    case LyapunovMethod::kAuto:
    case LyapunovMethod::kBartelsStewart: {
      if (!EnsureSchurVectors(message)) return Status::kNumericalFailure;
      const Matrix* U = triangular_input ? nullptr : &schur.U;
      internal::BartelsStewartSolve(IsContinuous(), schur.T, U, Qhat, symmetric, P, &work,
                                    bs_hints);
      return Status::kSuccess;
    }
    case LyapunovMethod::kHammarling: {
      // Q = B B^T from a symmetric eigendecomposition; Hammarling needs Q PSD.
      if (!symmetric) {
        *message = "Hammarling's method needs a symmetric positive semidefinite Q";
        return Status::kNotApplicable;
      }
      if (n == 0) {  // (Eigen's eigensolver reads past an empty matrix)
        P->resize(0, 0);
        return Status::kSuccess;
      }
      Eigen::SelfAdjointEigenSolver<Matrix> es(Qhat);
      if (es.info() != Eigen::Success) {
        *message = "eigendecomposition of Q failed";
        return Status::kNumericalFailure;
      }
      const double dmax = n ? es.eigenvalues().cwiseAbs().maxCoeff() : 0.0;
      const double dmin = n ? es.eigenvalues().minCoeff() : 0.0;
      if (dmin < -64.0 * n * std::numeric_limits<double>::epsilon() * dmax) {
        *message = "Hammarling's method needs a positive semidefinite Q (smallest eigenvalue " +
                   Num(dmin) + ")";
        return Status::kNotApplicable;
      }
      const Matrix B =
          es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
      if (!EnsureSchurVectors(message)) return Status::kNumericalFailure;
      internal::RealSchurForm full = schur;
      if (triangular_input) full.U = Matrix::Identity(n, n);
      Matrix L;
      const bool ok = IsContinuous() ? internal::HammarlingContinuous(full, B, &L, message)
                                     : internal::HammarlingDiscrete(full, B, &L, message);
      if (!ok) return Status::kNotApplicable;
      P->noalias() = L * L.transpose();
      return Status::kSuccess;
    }
    case LyapunovMethod::kSmith:
    case LyapunovMethod::kDoubling: {
      const bool doubling = method == LyapunovMethod::kDoubling;
      const int cap = doubling ? options.max_iterations : options.max_smith_iterations;
      const Matrix q(Qhat);  // the iterations take a Matrix: one copy beside O(n^3) per step
      internal::IterationResult r;
      if (IsContinuous()) {
        r = internal::CayleyContinuous(Ahat(), q, options.cayley_shift, doubling, tol, cap, P,
                                       &schur.eigenvalues);
      } else {
        r = doubling ? internal::DoublingStein(Ahat(), q, tol, cap, P)
                     : internal::SmithStein(Ahat(), q, tol, cap, P);
      }
      *iterations = r.iterations;
      warnings->insert(warnings->end(), r.warnings.begin(), r.warnings.end());
      if (!r.converged) {
        *message = r.message;
        return Status::kNotConverged;
      }
      return Status::kSuccess;
    }
    case LyapunovMethod::kSign: {
      if (!IsContinuous()) {
        *message = "the sign-function method solves continuous equations only";
        return Status::kNotApplicable;
      }
      const Matrix q(Qhat);  // as for Smith: one copy beside the Newton iteration
      const internal::IterationResult r =
          internal::SignContinuous(Ahat(), q, tol, options.max_iterations, P);
      *iterations = r.iterations;
      warnings->insert(warnings->end(), r.warnings.begin(), r.warnings.end());
      if (!r.converged) {
        *message = r.message;
        return r.message.find("not stable") != std::string::npos ? Status::kNotApplicable
                                                                  : Status::kNotConverged;
      }
      return Status::kSuccess;
    }
    case LyapunovMethod::kBlockTriangular: {
      if (generalized) {
        *message = "the block-triangular method does not take an E matrix";
        return Status::kNotApplicable;
      }
      if (!symmetric) {
        *message = "the block-triangular method needs a symmetric Q";
        return Status::kNotApplicable;
      }
      // compute() factorized the block solver whenever this method can be resolved.
      const LyapunovSummary bs = block_solver.solve(Qhat, P);
      warnings->insert(warnings->end(), bs.warnings.begin(), bs.warnings.end());
      if (bs.status != Status::kSuccess) {
        *message = bs.message;
        return bs.status;
      }
      block_residual = bs.relative_residual;
      block_residual_valid = true;
      return Status::kSuccess;
    }
  }
  *message = "unknown method";
  return Status::kNumericalFailure;
}

}  // namespace covprop
