// Names of the dense Lyapunov/Stein vocabulary (equation kinds, methods) and the validation of
// LyapunovOptions (lyapunov.hpp).
#include "covprop/solvers/lyapunov.hpp"
#include "covprop/core/internal/threads.hpp"

#include <cmath>
#include <string>
#include <vector>

namespace covprop {

const char* ToString(EquationKind kind) {
  return kind == EquationKind::kContinuous ? "continuous" : "discrete";
}

const char* ToString(LyapunovMethod method) {
  switch (method) {
    case LyapunovMethod::kAuto: return "auto";
    case LyapunovMethod::kBartelsStewart: return "bartels-stewart";
    case LyapunovMethod::kHammarling: return "hammarling";
    case LyapunovMethod::kSmith: return "smith";
    case LyapunovMethod::kDoubling: return "doubling";
    case LyapunovMethod::kSign: return "sign";
    case LyapunovMethod::kBlockTriangular: return "block-triangular";
  }
  return "unknown";
}

bool FromString(const std::string& text, EquationKind* kind) {
  if (text == "continuous") return *kind = EquationKind::kContinuous, true;
  if (text == "discrete") return *kind = EquationKind::kDiscrete, true;
  return false;
}

bool FromString(const std::string& text, LyapunovMethod* method) {
  for (LyapunovMethod m : {LyapunovMethod::kAuto, LyapunovMethod::kBartelsStewart,
                           LyapunovMethod::kHammarling, LyapunovMethod::kSmith,
                           LyapunovMethod::kDoubling, LyapunovMethod::kSign,
                           LyapunovMethod::kBlockTriangular}) {
    if (text == ToString(m)) return *method = m, true;
  }
  return false;
}

std::vector<std::string> LyapunovMethodNames() {
  return {"auto", "bartels-stewart", "hammarling", "smith", "doubling", "sign",
          "block-triangular"};
}

bool LyapunovOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!(tolerance > 0.0 && tolerance < 1.0)) return fail("tolerance must be in (0, 1)");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (max_smith_iterations < 1) return fail("max_smith_iterations must be >= 1");
  if (!(cayley_shift >= 0.0) || !std::isfinite(cayley_shift))
    return fail("cayley_shift must be a finite number >= 0 (0 = automatic)");
  if (refinement_steps < -1) return fail("refinement_steps must be -1 (auto), 0 or positive");
  if (refinement_auto_limit < 0) return fail("refinement_auto_limit must be >= 0");
  if (estimate_condition < -1 || estimate_condition > 1)
    return fail("estimate_condition must be -1 (auto), 0 or 1");
  if (condition_auto_limit < 0) return fail("condition_auto_limit must be >= 0");
  if (!(singularity_tolerance >= 0.0 && singularity_tolerance < 1.0))
    return fail("singularity_tolerance must be in [0, 1) (0 = default)");
  std::string threads;
  if (!internal::ValidThreadCount(num_threads, &threads)) return fail(threads);
  return true;
}

}  // namespace covprop
