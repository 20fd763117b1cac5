/// \file
/// The discrete-time autoregressive process AR(n) (eq. 4.75, docs/shaping-filters.md).

#include <Eigen/Eigenvalues>
#include <complex>
#include <limits>

#include "covprop/models/shaping_filters.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "shaping_filters_internal.hpp"

namespace covprop {

using namespace shaping_internal;

// --- AutoRegressive --------------------------------------------------------------------------

bool AutoRegressive::IsValid(std::string* error) const {
  if (coefficients.empty()) return Invalid(error, "ar: coefficients must hold at least one value");
  for (size_t i = 0; i < coefficients.size(); ++i)
    if (!std::isfinite(coefficients[i]))
      return Invalid(error, "ar: coefficient " + std::to_string(i + 1) + " is not finite");
  return Positive(sigma_w, "ar", "sigma_w", error);
}

DiscreteModel AutoRegressive::Discrete() const {
  Require(*this);
  const Eigen::Index n = static_cast<Eigen::Index>(coefficients.size());
  DiscreteModel d;
  d.Phi = Matrix::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) d.Phi(0, i) = coefficients[static_cast<size_t>(i)];
  for (Eigen::Index i = 1; i < n; ++i) d.Phi(i, i - 1) = 1.0;
  d.Qd = Matrix::Zero(n, n);
  d.Qd(0, 0) = sigma_w * sigma_w;
  return d;
}

bool AutoRegressive::IsStationary() const {
  Require(*this);
  const Matrix Phi = Discrete().Phi;
  Eigen::EigenSolver<Matrix> es(Phi, false);
  // A small margin: a root within rounding of the unit circle has no numerically meaningful
  // stationary covariance (the Stein equation is singular there).
  const double margin = 64.0 * std::numeric_limits<double>::epsilon() *
                        static_cast<double>(coefficients.size());
  return es.eigenvalues().cwiseAbs().maxCoeff() < 1.0 - margin;
}

std::optional<Matrix> AutoRegressive::StationaryCovariance() const {
  if (!IsStationary()) return std::nullopt;
  const DiscreteModel d = Discrete();
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(EquationKind::kDiscrete, d.Phi, d.Qd, &P);
  // No unique solution: a root on |z| = 1; any other failure: no usable stationary covariance.
  if (s.status != Status::kSuccess) return std::nullopt;
  return P;
}

std::optional<double> AutoRegressive::SteadyVariance() const {
  const auto P = StationaryCovariance();
  if (!P) return std::nullopt;
  return (*P)(0, 0);
}

double AutoRegressive::Autocorrelation(long lag) const {
  const auto P = StationaryCovariance();
  if (!P) throw InputError("ar: the process is not stationary");
  const Matrix Phi = Discrete().Phi;
  // psi(k) = e_1' Phi^|k| P e_1: propagate the column P e_1 k steps.
  Vector v = P->col(0);
  const long k = lag < 0 ? -lag : lag;
  for (long i = 0; i < k; ++i) v = (Phi * v).eval();
  return v(0);
}

double AutoRegressive::Psd(double omega) const {
  if (!IsStationary()) throw InputError("ar: the process is not stationary");
  std::complex<double> den(1.0, 0.0);
  for (size_t i = 0; i < coefficients.size(); ++i)
    den -= coefficients[i] * std::polar(1.0, -omega * static_cast<double>(i + 1));
  return sigma_w * sigma_w / std::norm(den);
}

}  // namespace covprop
