/// \file
/// The string-keyed registry of shaping filters (what a YAML model file names): one table row
/// per type name with its keys and its factory, MakeShapingFilter() checking the keys against
/// the row before the factory runs, and TypeName() for the way back.

#include <algorithm>
#include <cmath>

#include "covprop/models/shaping_filters.hpp"
#include "covprop/core/error.hpp"

namespace covprop {
namespace {

/// The parameters a factory reads, already checked against its row: every required key is
/// there, no key is unknown, every value is finite.
struct Arguments {
  const std::string& type;
  const ShapingParameters& scalars;
  const ShapingListParameters& lists;

  bool Has(const std::string& key) const { return scalars.count(key) > 0; }
  double Get(const std::string& key, double fallback = 0.0) const {
    const auto it = scalars.find(key);
    return it == scalars.end() ? fallback : it->second;
  }
};

/// One registered type name.
struct FilterType {
  std::string name;
  std::vector<std::string> required;
  std::vector<std::string> optional;
  std::vector<std::string> lists;  // list-valued keys (required)
  ShapingFilter (*make)(const Arguments&);
};

/// Exactly one of q and sigma; sigma means FromSigma (a = 0, b = 1).
ShapingFilter MakeSecondOrder(const Arguments& p) {
  if (p.Has("q") == p.Has("sigma"))
    throw InputError(p.type + ": give exactly one of the keys 'q' and 'sigma'");
  if (p.Has("sigma")) {
    if (p.Has("a") || p.Has("b"))
      throw InputError(p.type + ": keys 'a' and 'b' need 'q', not 'sigma'");
    return SecondOrderGaussMarkov::FromSigma(p.Get("sigma"), p.Get("omega_n"), p.Get("zeta"));
  }
  SecondOrderGaussMarkov f;
  f.omega_n = p.Get("omega_n");
  f.zeta = p.Get("zeta");
  f.q = p.Get("q");
  f.a = p.Get("a", 0.0);
  f.b = p.Get("b", 1.0);
  return f;
}

ShapingFilter MakeGaussMarkov(const Arguments& p) {
  return FirstOrderGaussMarkov{p.Get("sigma"), p.Get("tau")};
}
ShapingFilter MakeDrydenFirstOrder(const Arguments& p) {
  return DrydenFirstOrder{p.Get("sigma"), p.Get("length_scale"), p.Get("airspeed")};
}
ShapingFilter MakeDrydenSecondOrder(const Arguments& p) {
  return DrydenSecondOrder{p.Get("sigma"), p.Get("length_scale"), p.Get("airspeed")};
}

/// The registry, in the order of the list in shaping_filters.hpp (ShapingFilterTypeNames()).
const std::vector<FilterType>& Registry() {
  using A = const Arguments&;
  static const std::vector<std::string> dryden = {"sigma", "length_scale", "airspeed"};
  static const std::vector<FilterType> table = {
      {"white_noise", {"q"}, {}, {}, [](A p) -> ShapingFilter { return WhiteNoise{p.Get("q")}; }},
      {"random_constant", {"sigma"}, {}, {},
       [](A p) -> ShapingFilter { return RandomConstant{p.Get("sigma")}; }},
      {"random_walk", {"q"}, {"sigma0"}, {},
       [](A p) -> ShapingFilter { return RandomWalk{p.Get("q"), p.Get("sigma0")}; }},
      {"random_ramp", {}, {"q", "sigma0", "sigma_rate0"}, {},
       [](A p) -> ShapingFilter {
         return RandomRamp{p.Get("q"), p.Get("sigma0"), p.Get("sigma_rate0")};
       }},
      {"triple_integrator", {"q"}, {"sigma0", "sigma_rate0", "sigma_accel0"}, {},
       [](A p) -> ShapingFilter {
         return TripleIntegrator{p.Get("q"), p.Get("sigma0"), p.Get("sigma_rate0"),
                                 p.Get("sigma_accel0")};
       }},
      {"gauss_markov", {"sigma", "tau"}, {}, {}, MakeGaussMarkov},
      {"first_order_gauss_markov", {"sigma", "tau"}, {}, {}, MakeGaussMarkov},
      {"second_order_gauss_markov", {"omega_n", "zeta"}, {"q", "sigma", "a", "b"}, {},
       MakeSecondOrder},
      {"damped_oscillator", {"omega_r", "tau_d", "q"}, {}, {},
       [](A p) -> ShapingFilter {
         return SecondOrderGaussMarkov::FromResonator(p.Get("omega_r"), p.Get("tau_d"),
                                                      p.Get("q"));
       }},
      {"sinusoid", {"sigma", "omega0"}, {}, {},
       [](A p) -> ShapingFilter { return Sinusoid{p.Get("sigma"), p.Get("omega0")}; }},
      {"ar", {"sigma_w"}, {}, {"coefficients"},
       [](A p) -> ShapingFilter {
         return AutoRegressive{p.lists.at("coefficients"), p.Get("sigma_w")};
       }},
      {"dryden_longitudinal", dryden, {}, {}, MakeDrydenFirstOrder},
      {"dryden_vertical_first_order", dryden, {}, {}, MakeDrydenFirstOrder},
      {"dryden_lateral_first_order", dryden, {}, {}, MakeDrydenFirstOrder},
      {"dryden_vertical", dryden, {}, {}, MakeDrydenSecondOrder},
      {"dryden_lateral", dryden, {}, {}, MakeDrydenSecondOrder},
      // The axis-free names TypeName() reports (a Dryden struct does not record its axis), so
      // that every TypeName() builds its filter again.
      {"dryden_first_order", dryden, {}, {}, MakeDrydenFirstOrder},
      {"dryden_second_order", dryden, {}, {}, MakeDrydenSecondOrder},
  };
  return table;
}

const FilterType& TypeNamed(const std::string& type) {
  for (const FilterType& t : Registry())
    if (t.name == type) return t;
  std::string names;
  for (const FilterType& t : Registry()) names += (names.empty() ? "" : ", ") + t.name;
  throw InputError("unknown shaping filter type '" + type + "' (valid: " + names + ")");
}

bool Contains(const std::vector<std::string>& keys, const std::string& key) {
  return std::find(keys.begin(), keys.end(), key) != keys.end();
}

template <typename... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <typename... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

}  // namespace

std::vector<std::string> ShapingFilterTypeNames() {
  std::vector<std::string> names;
  for (const FilterType& t : Registry()) names.push_back(t.name);
  return names;
}

std::vector<std::string> ShapingFilterRequiredKeys(const std::string& type) {
  const FilterType& t = TypeNamed(type);
  std::vector<std::string> keys = t.lists;
  keys.insert(keys.end(), t.required.begin(), t.required.end());
  return keys;
}

std::vector<std::string> ShapingFilterOptionalKeys(const std::string& type) {
  return TypeNamed(type).optional;
}

ShapingFilter MakeShapingFilter(const std::string& type, const ShapingParameters& parameters,
                                const ShapingListParameters& lists) {
  const FilterType& t = TypeNamed(type);
  for (const auto& [key, value] : parameters) {
    if (Contains(t.lists, key))
      throw InputError(type + ": key '" + key + "' must be a list of numbers");
    if (!Contains(t.required, key) && !Contains(t.optional, key))
      throw InputError(type + ": unknown key '" + key + "'");
    if (!std::isfinite(value)) throw InputError(type + ": key '" + key + "' is not finite");
  }
  for (const auto& [key, values] : lists) {
    if (Contains(t.required, key) || Contains(t.optional, key))
      throw InputError(type + ": key '" + key + "' must be a number, not a list");
    if (!Contains(t.lists, key)) throw InputError(type + ": unknown key '" + key + "'");
  }
  for (const auto& key : t.required)
    if (!parameters.count(key)) throw InputError(type + ": missing key '" + key + "'");
  for (const auto& key : t.lists)
    if (!lists.count(key)) throw InputError(type + ": missing key '" + key + "'");

  const ShapingFilter filter = t.make(Arguments{type, parameters, lists});
  std::string error;
  if (!IsValid(filter, &error)) throw InputError(error);
  return filter;
}

std::string TypeName(const ShapingFilter& filter) {
  return std::visit(
      Overloaded{
          [](const WhiteNoise&) { return std::string("white_noise"); },
          [](const RandomConstant&) { return std::string("random_constant"); },
          [](const RandomWalk&) { return std::string("random_walk"); },
          [](const RandomRamp&) { return std::string("random_ramp"); },
          [](const TripleIntegrator&) { return std::string("triple_integrator"); },
          [](const FirstOrderGaussMarkov&) { return std::string("gauss_markov"); },
          [](const SecondOrderGaussMarkov&) { return std::string("second_order_gauss_markov"); },
          [](const Sinusoid&) { return std::string("sinusoid"); },
          [](const AutoRegressive&) { return std::string("ar"); },
          [](const DrydenFirstOrder&) { return std::string("dryden_first_order"); },
          [](const DrydenSecondOrder&) { return std::string("dryden_second_order"); }},
      filter);
}

}  // namespace covprop
