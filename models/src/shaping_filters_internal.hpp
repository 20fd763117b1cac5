#pragma once
/// \file
/// Checks and the model constructor shared by the shaping-filter families
/// (shaping_filters_*.cpp); private to models/src.

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/models/internal/format.hpp"

namespace covprop::shaping_internal {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

/// name > 0 and finite.
inline bool Positive(double v, const char* filter, const char* name, std::string* error) {
  if (std::isfinite(v) && v > 0) return true;
  return Invalid(error, std::string(filter) + ": " + name + " must be finite and > 0, got " +
                            FormatNumber(v));
}

/// name >= 0 and finite.
inline bool NonNegative(double v, const char* filter, const char* name, std::string* error) {
  if (std::isfinite(v) && v >= 0) return true;
  return Invalid(error, std::string(filter) + ": " + name + " must be finite and >= 0, got " +
                            FormatNumber(v));
}

/// Throws covprop::InputError with IsValid's reason.
template <typename T>
void Require(const T& filter) {
  std::string error;
  if (!filter.IsValid(&error)) throw InputError(error);
}

inline void RequireStep(double dt) {
  if (!(std::isfinite(dt) && dt > 0))
    throw InputError("shaping filter: dt must be finite and > 0, got " + FormatNumber(dt));
}

inline Matrix Scalar(double v) { return Matrix::Constant(1, 1, v); }

/// A model of n states in one block, one noise entering through g (if g is non-empty), output
/// H = e_1'.
inline LinearModel MakeModel(const std::string& block, const std::vector<std::string>& local_names,
                             const Matrix& F, const Vector& g, double q) {
  LinearModel m;
  m.states.AddBlock(block, local_names);
  const Eigen::Index n = F.rows();
  m.F = F;
  if (g.size() > 0) {
    m.G = g;
    m.Qc = Matrix::Constant(1, 1, q);
    m.noise_names = {block + ".w"};
  } else {
    m.G = Matrix::Zero(n, 0);
    m.Qc = Matrix::Zero(0, 0);
  }
  m.H = Matrix::Zero(1, n);
  if (n > 0) m.H(0, 0) = 1.0;
  m.R = Matrix::Zero(1, 1);
  m.output_names = {block + ".y"};
  m.Validate();
  return m;
}

}  // namespace covprop::shaping_internal
