#pragma once
/// \file
/// The one symmetrization of covprop: a matrix that is symmetric in exact arithmetic (a
/// covariance after a product, W = G Qc G^T) is made exactly symmetric by averaging its two
/// triangles in place.

#include <Eigen/Core>

namespace covprop {

/// For every i > j: m(i, j) = m(j, i) = 0.5 * (m(i, j) + m(j, i)); the diagonal is untouched.
/// Square m (a Matrix, a block or a Map). In place, so no temporary and no aliasing; the same
/// bits as `0.5 * (m + m^T)` (the sum is commutative and the halving exact) except that a
/// diagonal entry above DBL_MAX / 2 stays finite. Column by column, the order every caller
/// had, so results are bitwise those of the loops it replaced.
template <typename Derived>
inline void Symmetrize(Eigen::MatrixBase<Derived>* m) {
  Derived& a = m->derived();
  for (Eigen::Index j = 0; j < a.cols(); ++j)
    for (Eigen::Index i = j + 1; i < a.rows(); ++i) {
      const double v = 0.5 * (a(i, j) + a(j, i));
      a(i, j) = v;
      a(j, i) = v;
    }
}

}  // namespace covprop
