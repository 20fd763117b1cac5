#include "covprop/analysis/allan_theory.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>
#include <tbb/parallel_for.h>

#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/internal/threads.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/solvers/discretization.hpp"

namespace covprop {

std::vector<double> LogTauGrid(double tau_min, double tau_max, int points) {
  if (!(std::isfinite(tau_min) && std::isfinite(tau_max) && tau_min > 0.0 && tau_max >= tau_min))
    throw InputError("tau grid: need finite 0 < tau_min <= tau_max");
  if (points < 1 || points > 1000000) throw InputError("tau grid: points must be in [1, 1000000]");
  if (points > 1 && !(tau_min < tau_max))
    throw InputError("tau grid: tau_min must be smaller than tau_max for more than one point");
  std::vector<double> tau(static_cast<size_t>(points));
  for (int k = 0; k < points; ++k)
    tau[static_cast<size_t>(k)] =
        points == 1 ? tau_min
                    : tau_min * std::pow(tau_max / tau_min, static_cast<double>(k) / (points - 1));
  if (points > 1) tau.back() = tau_max;  // exactly the requested end
  return tau;
}

bool AllanTheoryOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (max_doublings < 1 || max_doublings > 200) return fail("max_doublings must be in [1, 200]");
  if (!(tolerance > 0.0 && tolerance <= 1e-3)) return fail("tolerance must be in (0, 1e-3]");
  if (!internal::ValidThreadCount(num_threads, error)) return false;
  return true;
}

std::vector<double> AllanTheorySummary::adev() const {
  std::vector<double> out(avar.size());
  for (size_t i = 0; i < avar.size(); ++i) out[i] = std::sqrt(avar[i]);
  return out;
}

namespace {

struct PointResult {
  double avar = std::numeric_limits<double>::quiet_NaN();
  bool converged = false;
};

// One tau: augmented Van Loan for [x; theta], then the limit of g P(T) g' by doubling T.
PointResult AllanAt(const Matrix& Aaug, const Matrix& Waug, const Matrix& P0, double tau,
                    double t_min, const AllanTheoryOptions& options) {
  const Eigen::Index n = Aaug.rows() - 1;
  const DiscretizationSummary d = Discretize(Aaug, Waug, tau);
  const Matrix& Pa = d.Phi;
  const Matrix& Qa = d.Qd;
  // Noise inside the windows: N = c n1 + e_theta' n2, c = e_theta' (Phi - 2 I), n1, n2
  // independent with covariance Qa (docs/allan.md#theory).
  Eigen::RowVectorXd c = Pa.row(n);
  c(n) -= 2.0;
  const double var_noise = (c * Qa * c.transpose())(0, 0) + Qa(n, n);
  PointResult out;
  if (n == 0) {
    out.avar = var_noise / (2.0 * tau * tau);
    out.converged = std::isfinite(out.avar);
    return out;
  }
  // g = h Psi(tau) (Phi_x - I); h Psi(tau) is the theta row of the augmented Phi.
  Matrix Phi = Pa.topLeftCorner(n, n);
  Matrix W = Qa.topLeftCorner(n, n);
  Matrix PhiMinusI = Phi;
  PhiMinusI.diagonal().array() -= 1.0;
  const Eigen::RowVectorXd g = Pa.row(n).head(n) * PhiMinusI;
  Matrix P = P0;
  double s = (g * P * g.transpose())(0, 0);
  double T = 0.0, step = tau;
  int quiet = 0;
  for (int k = 0; k < options.max_doublings; ++k) {
    P = (Phi * P * Phi.transpose() + W).eval();
    P = (0.5 * (P + P.transpose())).eval();
    T += step;
    const double s_new = (g * P * g.transpose())(0, 0);
    if (!std::isfinite(s_new)) return out;
    const double change = std::abs(s_new - s);
    s = s_new;
    // What rounding can resolve in g P g' (an exactly invariant P0 of a noise-free oscillator
    // still moves by that much under the computed Phi).
    const double floor = 64.0 * std::numeric_limits<double>::epsilon() *
                         (g.cwiseAbs() * P.cwiseAbs() * g.cwiseAbs().transpose())(0, 0);
    const double total = std::abs(s) + var_noise + floor / options.tolerance;
    quiet = change <= options.tolerance * total ? quiet + 1 : 0;
    if (quiet >= 2 && T >= t_min) {
      out.converged = true;
      break;
    }
    W = (W + Phi * W * Phi.transpose()).eval();
    Phi = (Phi * Phi).eval();
    step *= 2.0;
  }
  out.avar = (s + var_noise) / (2.0 * tau * tau);
  if (!out.converged || !std::isfinite(out.avar))
    out.avar = std::numeric_limits<double>::quiet_NaN();
  return out;
}

}  // namespace

AllanTheorySummary TheoreticalAllanVariance(const LinearModel& model, const Matrix& P0,
                                            const Vector& h, double r,
                                            const std::vector<double>& tau,
                                            const AllanTheoryOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw InputError("AllanTheoryOptions: " + why);
  model.Validate();
  const Eigen::Index n = model.num_states();
  if (P0.rows() != n || P0.cols() != n) throw InputError("Allan variance: P0 must be n x n");
  if (h.size() != n) throw InputError("Allan variance: the output row must have n entries");
  if (!P0.allFinite() || !h.allFinite() || !std::isfinite(r) || r < 0.0)
    throw InputError("Allan variance: P0, h must be finite and r finite >= 0");
  if (n > 0 && !(P0 - P0.transpose()).isZero(1e-12 * std::max(1.0, P0.cwiseAbs().maxCoeff())))
    throw InputError("Allan variance: P0 must be symmetric");
  if (tau.empty()) throw InputError("Allan variance: no averaging times");
  for (double t : tau)
    if (!(std::isfinite(t) && t > 0.0))
      throw InputError("Allan variance: every tau must be finite and > 0");

  // Augmented model: x' = F x + G w, theta' = h x + v.
  Matrix A = Matrix::Zero(n + 1, n + 1), Wa = Matrix::Zero(n + 1, n + 1);
  A.topLeftCorner(n, n) = model.F;
  A.row(n).head(n) = h.transpose();
  if (n > 0) {
    Matrix W = model.G * model.Qc * model.G.transpose();
    Wa.topLeftCorner(n, n) = 0.5 * (W + W.transpose());
  }
  Wa(n, n) = r;
  // Stable modes must have forgotten P0: T at least 40 of their time constants.
  double t_min = 0.0;
  if (n > 0) {
    const Eigen::VectorXcd eig = Eigen::EigenSolver<Matrix>(model.F, false).eigenvalues();
    const double scale = std::max(1.0, model.F.cwiseAbs().maxCoeff());
    for (Eigen::Index i = 0; i < eig.size(); ++i)
      if (eig(i).real() < -1e-12 * scale) t_min = std::max(t_min, 40.0 / -eig(i).real());
  }

  AllanTheorySummary out;
  out.tau = tau;
  std::vector<PointResult> points(tau.size());
  internal::WithThreads(options.num_threads, [&] {
    tbb::parallel_for(size_t{0}, tau.size(), [&](size_t i) {
      if (CancellationRequested()) return;
      points[i] = AllanAt(A, Wa, P0, tau[i], t_min, options);
    });
  });
  out.avar.resize(tau.size());
  size_t bad = 0;
  for (size_t i = 0; i < tau.size(); ++i) {
    out.avar[i] = points[i].avar;
    if (!points[i].converged) ++bad;
  }
  if (CancellationRequested()) {
    out.status = Status::kCancelled;
    out.message = "cancelled (interrupt)";
  } else if (bad > 0) {
    out.status = Status::kNotApplicable;
    out.message = "the Allan variance grows with time at " + std::to_string(bad) + " of " +
                  std::to_string(tau.size()) +
                  " averaging times (a random walk of the rate's slope, or an unstable mode)";
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

AllanTheorySummary TheoreticalAllanVariance(const LinearModel& model, const Matrix& P0,
                                            const std::string& output,
                                            const std::vector<double>& tau,
                                            const AllanTheoryOptions& options) {
  const auto it = std::find(model.output_names.begin(), model.output_names.end(), output);
  Vector h = Vector::Zero(model.num_states());
  double r = 0.0;
  if (it != model.output_names.end()) {
    const Eigen::Index k = it - model.output_names.begin();
    if (model.H.rows() <= k || model.H.cols() != model.num_states())
      throw InputError("Allan variance: H does not match the output names");
    h = model.H.row(k).transpose();
    r = model.R.rows() > k ? model.R(k, k) : 0.0;
  } else if (const auto i = model.states.Find(output)) {
    h(*i) = 1.0;
  } else {
    throw InputError("Allan variance: the model has no output or state named '" + output + "'");
  }
  return TheoreticalAllanVariance(model, P0, h, r, tau, options);
}

}  // namespace covprop
