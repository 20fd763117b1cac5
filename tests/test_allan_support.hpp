#pragma once
// Shared by the Allan tests: exact increment samples of a model output.
#include <vector>

#include "covprop/analysis/monte_carlo.hpp"
#include "covprop/core/linear_model.hpp"
#include "test_paths.hpp"

namespace covprop {

// The model augmented with the integrated output theta' = h x + v, so that theta's increments
// are the exact sample averages the theory is about.
inline LinearModel WithPhase(const LinearModel& m, const Vector& h, double r) {
  const Eigen::Index n = m.num_states(), q = m.num_noises();
  LinearModel a;
  a = m;
  a.states.AddBlock("phase", {"theta"});
  a.F = Matrix::Zero(n + 1, n + 1);
  a.F.topLeftCorner(n, n) = m.F;
  a.F.row(n).head(n) = h.transpose();
  a.G = Matrix::Zero(n + 1, q + 1);
  a.G.topLeftCorner(n, q) = m.G;
  a.G(n, q) = 1.0;
  a.Qc = Matrix::Zero(q + 1, q + 1);
  a.Qc.topLeftCorner(q, q) = m.Qc;
  a.Qc(q, q) = r;
  a.noise_names.push_back("phase.v");
  a.H = Matrix::Zero(0, n + 1);
  a.R = Matrix::Zero(0, 0);
  a.output_names.clear();
  return a;
}

// Increments of theta = int (h x + v) over each sample of one path (run `run` of `seed`).
inline Matrix PhaseIncrements(const LinearModel& m, const Matrix& P0, const Vector& h, double r,
                              double dt, long long steps, std::uint64_t seed, long long run) {
  const LinearModel a = WithPhase(m, h, r);
  Matrix Pa = Matrix::Zero(a.num_states(), a.num_states());
  Pa.topLeftCorner(m.num_states(), m.num_states()) = P0;
  const Matrix path = SamplePath(a, Pa, dt, steps, seed, run);
  const Eigen::Index t = a.num_states() - 1;
  Matrix inc(steps, 1);
  for (long long k = 0; k < steps; ++k) inc(k, 0) = path(t, k + 1) - path(t, k);
  return inc;
}

}  // namespace covprop
