#pragma once
/// \file
/// The two-state model the analysis tests (library and CLI) share, with its closed-form
/// variances: x a random walk (q = 0.3, sigma0 = 2), y a Gauss-Markov process with tau = 2
/// (F = -0.5, q = 0.8, sigma0 = 0.1).

#include <cmath>

#include "test_paths.hpp"

namespace covprop::test {

inline constexpr const char* kWalkAndGmModel = R"(name: walk_and_gm
dt: 0.5
duration: 10
blocks:
  - name: walk
    type: custom
    states: [x]
    units: [m]
    F: [[0.0]]
    G: [[1.0]]
    Qc: [[0.3]]
    noises: [w]
    initial_sigma: [2.0]
  - name: gm
    type: custom
    states: [y]
    units: [m/s]
    F: [[-0.5]]
    G: [[1.0]]
    Qc: [[0.8]]
    noises: [v]
    initial_sigma: [0.1]
)";

/// Var x(t) = sigma0^2 + q t.
inline double WalkVar(double t) { return 4.0 + 0.3 * t; }
/// The part of Var y(t) from P0: e^{-2t/tau} sigma0^2.
inline double GmP0Part(double t) { return std::exp(-t) * 0.01; }
/// The part of Var y(t) from the noise: (q tau / 2)(1 - e^{-2t/tau}).
inline double GmNoisePart(double t) { return 0.8 * (1 - std::exp(-t)); }
inline double GmVar(double t) { return GmP0Part(t) + GmNoisePart(t); }

}  // namespace covprop::test
