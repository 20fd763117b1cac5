#pragma once
/// \file
/// Small argument checks shared by the solvers: sizes in messages, finiteness, exact symmetry.

#include <cmath>
#include <stdexcept>
#include <string>

#include "covprop/core/types.hpp"
#include "covprop/core/error.hpp"

namespace covprop {

/// "rows x cols", for messages.
inline std::string SizeText(const Eigen::Ref<const Matrix>& m) {
  return std::to_string(m.rows()) + " x " + std::to_string(m.cols());
}

/// Throws covprop::InputError naming `name` and the first non-finite entry (1-based).
inline void RequireFinite(const Eigen::Ref<const Matrix>& m, const char* name) {
  if (m.allFinite()) return;  // vectorized; the loop below only locates the first bad entry
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m(i, j)))
        throw InputError(std::string(name) + " has a non-finite entry at (" +
                                    std::to_string(i + 1) + ", " + std::to_string(j + 1) + ")");
}

/// Square and bitwise symmetric (covprop solves a Q that is not exactly symmetric as given).
inline bool IsExactlySymmetric(const Eigen::Ref<const Matrix>& m) {
  if (m.rows() != m.cols()) return false;
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = j + 1; i < m.rows(); ++i)
      if (m(i, j) != m(j, i)) return false;
  return true;
}

}  // namespace covprop
