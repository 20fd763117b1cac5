#pragma once
/// \file
/// A three-state model (position, velocity, a Gauss-Markov bias) with one two-row measurement,
/// shared by the aided-analysis tests: once with a full R = [[4, 2], [2, 5]] (the vector Joseph
/// update) and once in its whitened form z' = L^{-1} z, H' = L^{-1} H, R' = I, where
/// R = L L^T, L = [[2, 0], [1, 2]], L^{-1} = [[0.5, 0], [-0.25, 0.5]] (sequential scalar updates).

#include <string>

namespace covprop_test {

inline std::string ThreeStateModelWithFullR() {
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
  - name: z
    rows: [{states: {a.p: 1}}, {states: {a.v: 1, a.b: 1}}]
    R: [[4.0, 2.0], [2.0, 5.0]]
    period: 0.5
)";
}

inline std::string ThreeStateModelWhitened() {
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
  - name: z
    rows: [{states: {a.p: 0.5}}, {states: {a.p: -0.25, a.v: 0.5, a.b: 0.5}}]
    sigma: 1.0
    period: 0.5
)";
}

}  // namespace covprop_test
