/// \file
/// The operations on the ShapingFilter variant: each forwards to the filter's member, or says why
/// the filter has none (white noise has no state, AR is discrete-time, a nonstationary filter
/// has no autocorrelation or PSD).

#include <cmath>
#include <type_traits>

#include "covprop/models/shaping_filters.hpp"
#include "shaping_filters_internal.hpp"

namespace covprop {

using namespace shaping_internal;

bool IsValid(const ShapingFilter& filter, std::string* error) {
  return std::visit([error](const auto& f) { return f.IsValid(error); }, filter);
}

bool IsStationary(const ShapingFilter& filter) {
  return std::visit(
      [](const auto& f) -> bool {
        using T = std::decay_t<decltype(f)>;
        Require(f);
        if constexpr (std::is_same_v<T, WhiteNoise>) {
          return true;
        } else if constexpr (std::is_same_v<T, AutoRegressive>) {
          return f.IsStationary();
        } else {
          return f.StationaryCovariance().has_value();
        }
      },
      filter);
}

bool IsDiscreteTime(const ShapingFilter& filter) {
  return std::holds_alternative<AutoRegressive>(filter);
}

LinearModel ToLinearModel(const ShapingFilter& filter, const std::string& block_name) {
  return std::visit(
      [&](const auto& f) -> LinearModel {
        using T = std::decay_t<decltype(f)>;
        if constexpr (std::is_same_v<T, AutoRegressive>) {
          throw InputError(
              "ar: a discrete-time process has no continuous model (use its Discrete())");
        } else {
          return f.Model(block_name);
        }
      },
      filter);
}

double Autocorrelation(const ShapingFilter& filter, double tau) {
  return std::visit(
      [&](const auto& f) -> double {
        using T = std::decay_t<decltype(f)>;
        if constexpr (std::is_same_v<T, AutoRegressive>) {
          if (!(std::isfinite(tau) && tau == std::round(tau)))
            throw InputError("ar: the lag must be an integer, got " + FormatNumber(tau));
          return f.Autocorrelation(static_cast<long>(tau));
        } else if constexpr (requires { f.Autocorrelation(tau); }) {
          return f.Autocorrelation(tau);
        } else {
          Require(f);
          throw InputError(TypeName(filter) +
                           " is not stationary: no autocorrelation psi(tau)");
        }
      },
      filter);
}

double PowerSpectralDensity(const ShapingFilter& filter, double omega) {
  return std::visit(
      [&](const auto& f) -> double {
        if constexpr (requires { f.Psd(omega); }) {
          return f.Psd(omega);
        } else {
          Require(f);
          throw InputError(TypeName(filter) + " is not stationary: no PSD");
        }
      },
      filter);
}

std::optional<double> SteadyVariance(const ShapingFilter& filter) {
  return std::visit([](const auto& f) { return f.SteadyVariance(); }, filter);
}

std::optional<Matrix> StationaryCovariance(const ShapingFilter& filter) {
  return std::visit(
      [](const auto& f) -> std::optional<Matrix> {
        if constexpr (requires { f.StationaryCovariance(); }) {
          return f.StationaryCovariance();
        } else {
          return std::nullopt;
        }
      },
      filter);
}

Matrix InitialCovariance(const ShapingFilter& filter) {
  return std::visit(
      [](const auto& f) -> Matrix {
        using T = std::decay_t<decltype(f)>;
        if constexpr (std::is_same_v<T, WhiteNoise>) {
          Require(f);
          return Matrix::Zero(0, 0);
        } else if constexpr (std::is_same_v<T, AutoRegressive>) {
          auto P = f.StationaryCovariance();
          if (!P) throw InputError("ar: the process is not stationary");
          return *P;
        } else {
          return f.InitialCovariance();
        }
      },
      filter);
}

std::optional<DiscreteModel> ExactDiscretization(const ShapingFilter& filter, double dt) {
  RequireStep(dt);
  return std::visit(
      [&](const auto& f) -> std::optional<DiscreteModel> {
        using T = std::decay_t<decltype(f)>;
        if constexpr (std::is_same_v<T, WhiteNoise>) {
          Require(f);
          return std::nullopt;
        } else if constexpr (std::is_same_v<T, AutoRegressive>) {
          return f.Discrete();
        } else {
          return f.Discrete(dt);
        }
      },
      filter);
}

}  // namespace covprop
