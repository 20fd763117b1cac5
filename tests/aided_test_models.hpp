#pragma once
/// \file
/// Model texts shared by the aided-analysis tests (tests/test_aided_analysis.cpp,
/// tests/test_aided_budget.cpp).

#include <string>

namespace covprop_test {

/// x a random constant (sigma0 = 2, dt 0.25, 10 s), up to its `measurements:` key: the caller
/// appends the measurements.
inline std::string RandomConstantModelHead() {
  return R"(name: rc
dt: 0.25
duration: 10
blocks:
  - name: c
    type: custom
    states: [x]
    F: [[0.0]]
    initial_sigma: [2.0]
measurements:
)";
}

/// A three-state model (position, velocity, a Gauss-Markov bias) up to its `measurements:` key.
inline std::string ThreeStateModelHead() {
  return R"(name: three
dt: 0.1
duration: 5
blocks:
  - name: a
    type: custom
    states: [p, v, b]
    F: [[0, 1, 0], [0, 0, 1], [0, 0, -0.2]]
    G: [[0], [1], [0.5]]
    Qc: [[0.04]]
    P0: [[1.0, 0.1, 0.0], [0.1, 0.5, 0.05], [0.0, 0.05, 0.3]]
measurements:
)";
}

/// The three-state model with one two-row measurement and a full R = [[4, 2], [2, 5]] (the vector
/// Joseph update).
inline std::string ThreeStateModelWithFullR() {
  return ThreeStateModelHead() + R"(  - name: z
    rows: [{states: {a.p: 1}}, {states: {a.v: 1, a.b: 1}}]
    R: [[4.0, 2.0], [2.0, 5.0]]
    period: 0.5
)";
}

/// The same measurement whitened: z' = L^{-1} z, H' = L^{-1} H, R' = I, where R = L L^T,
/// L = [[2, 0], [1, 2]], L^{-1} = [[0.5, 0], [-0.25, 0.5]] (sequential scalar updates).
inline std::string ThreeStateModelWhitened() {
  return ThreeStateModelHead() + R"(  - name: z
    rows: [{states: {a.p: 0.5}}, {states: {a.p: -0.25, a.v: 0.5, a.b: 0.5}}]
    sigma: 1.0
    period: 0.5
)";
}

}  // namespace covprop_test
