#include "covprop/analysis/allan_theory.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <complex>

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

using CMatrix = Eigen::MatrixXcd;
using Complex = std::complex<double>;

// A X + X B^H = C for upper-triangular A (p x p) and B (q x q), in place (back substitution
// from the bottom-right corner). False when some A(i,i) + conj(B(j,j)) vanishes.
bool SolveTriangularSylvesterH(const CMatrix& A, const CMatrix& B, CMatrix* C) {
  CMatrix& X = *C;
  for (Eigen::Index i = A.rows() - 1; i >= 0; --i)
    for (Eigen::Index j = B.rows() - 1; j >= 0; --j) {
      Complex v = X(i, j);
      for (Eigen::Index k = i + 1; k < A.rows(); ++k) v -= A(i, k) * X(k, j);
      for (Eigen::Index l = j + 1; l < B.rows(); ++l) v -= X(i, l) * std::conj(B(j, l));
      const Complex d = A(i, i) + std::conj(B(j, j));
      if (d == Complex(0.0)) return false;
      X(i, j) = v / d;
    }
  return true;
}

// A Y - Y B = C for upper-triangular A, B with disjoint spectra, in place.
void SolveTriangularSylvester(const CMatrix& A, const CMatrix& B, CMatrix* C) {
  CMatrix& Y = *C;
  for (Eigen::Index i = A.rows() - 1; i >= 0; --i)
    for (Eigen::Index j = 0; j < B.rows(); ++j) {
      Complex v = Y(i, j);
      for (Eigen::Index k = i + 1; k < A.rows(); ++k) v -= A(i, k) * Y(k, j);
      for (Eigen::Index l = 0; l < j; ++l) v += Y(i, l) * B(l, j);
      Y(i, j) = v / (A(i, i) - B(j, j));
    }
}

// The tau-independent part of the theory: F = V diag(T_s, T_m) V^{-1} with T_s the stable
// modes (Re lambda < -delta) and T_m the rest (complex Schur form, reordered by Givens swaps,
// then decoupled by a Sylvester equation). P_inf is the limit covariance: the stationary
// covariance of the stable modes and their stationary cross-covariance with the others, and
// P0 projected on the marginal modes (which never forget it); Pm0, Wm: P0 and W projected on
// the marginal modes, for the stationarity check (docs/allan.md#theory).
struct ModeSplit {
  Matrix P_inf;
  Matrix Pm0, Wm;
  Eigen::Index marginal = 0;
  bool ok = true;
};

ModeSplit SplitModes(const Matrix& F, const Matrix& W, const Matrix& P0) {
  const Eigen::Index n = F.rows();
  ModeSplit out;
  const double delta = 1e-9 * std::max(1.0, F.cwiseAbs().maxCoeff());
  Eigen::ComplexSchur<CMatrix> schur(CMatrix(F.cast<Complex>()));
  CMatrix T = schur.matrixT(), U = schur.matrixU();
  auto stable = [&](Eigen::Index i) { return T(i, i).real() < -delta; };
  // Bubble the stable eigenvalues to the top; each swap is the unitary similarity whose first
  // column is the eigenvector of the 2 x 2 block for its lower eigenvalue.
  for (bool swapped = true; swapped;) {
    swapped = false;
    for (Eigen::Index k = 0; k + 1 < n; ++k) {
      if (stable(k) || !stable(k + 1)) continue;
      const Complex t11 = T(k, k), t22 = T(k + 1, k + 1);
      Eigen::Vector2cd v(T(k, k + 1), t22 - t11);
      v.normalize();
      Eigen::Matrix2cd G;
      G << v(0), -std::conj(v(1)), v(1), std::conj(v(0));
      T.middleRows(k, 2) = (G.adjoint() * T.middleRows(k, 2)).eval();
      T.middleCols(k, 2) = (T.middleCols(k, 2) * G).eval();
      U.middleCols(k, 2) = (U.middleCols(k, 2) * G).eval();
      T(k + 1, k) = 0.0;
      T(k, k) = t22;
      T(k + 1, k + 1) = t11;
      swapped = true;
    }
  }
  Eigen::Index s = 0;
  while (s < n && stable(s)) ++s;
  const Eigen::Index m = n - s;
  out.marginal = m;
  const CMatrix Ts = T.topLeftCorner(s, s), Tm = T.bottomRightCorner(m, m);
  // Decouple: Ts Y - Y Tm = -T_sm; V = U [[I, Y], [0, I]], V^{-1} = [[I, -Y], [0, I]] U^H.
  CMatrix Y = -T.topRightCorner(s, m);
  SolveTriangularSylvester(Ts, Tm, &Y);
  const CMatrix Us = U.leftCols(s), Um = U.rightCols(m);
  const CMatrix Vs = Us, Vm = Us * Y + Um;
  const CMatrix Ls = Us.adjoint() - Y * Um.adjoint(), Lm = Um.adjoint();
  const CMatrix Wc = W.cast<Complex>(), P0c = P0.cast<Complex>();
  // Stationary covariance of the stable modes and their cross-covariance with the others:
  // Ts P + P Ts^H + Ls W Ls^H = 0, Ts X + X Tm^H + Ls W Lm^H = 0 (both converge as t grows).
  CMatrix Pss = -(Ls * Wc * Ls.adjoint());
  CMatrix Xsm = -(Ls * Wc * Lm.adjoint());
  out.ok = SolveTriangularSylvesterH(Ts, Ts, &Pss) && SolveTriangularSylvesterH(Ts, Tm, &Xsm);
  const CMatrix Pmm = Lm * P0c * Lm.adjoint();
  const CMatrix Pc = Vs * Pss * Vs.adjoint() + Vs * Xsm * Vm.adjoint() +
                     Vm * Xsm.adjoint() * Vs.adjoint() + Vm * Pmm * Vm.adjoint();
  out.P_inf = Pc.real();
  out.P_inf = (0.5 * (out.P_inf + out.P_inf.transpose())).eval();
  const Matrix Pi_m = (Vm * Lm).real();  // spectral projector on the marginal modes
  out.Pm0 = Pi_m * P0 * Pi_m.transpose();
  out.Pm0 = (0.5 * (out.Pm0 + out.Pm0.transpose())).eval();
  out.Wm = Pi_m * W * Pi_m.transpose();
  out.Wm = (0.5 * (out.Wm + out.Wm.transpose())).eval();
  if (!out.P_inf.allFinite() || !out.Pm0.allFinite() || !out.Wm.allFinite()) out.ok = false;
  return out;
}

struct PointResult {
  double avar = std::numeric_limits<double>::quiet_NaN();
  bool converged = false;
};

// g P g' and its rounding scale |g| |P| |g|'.
double Quadratic(const Eigen::RowVectorXd& g, const Matrix& P, double* scale) {
  *scale += (g.cwiseAbs() * P.cwiseAbs() * g.cwiseAbs().transpose())(0, 0);
  return (g * P * g.transpose())(0, 0);
}

// One tau: augmented Van Loan for [x; theta] gives g and Var N; g P_inf g' the rest. The
// marginal modes' share must not depend on t: checked at t = tau and 64 tau.
PointResult AllanAt(const Matrix& Aaug, const Matrix& Waug, const ModeSplit& split, double tau,
                    const AllanTheoryOptions& options) {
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
  if (!split.ok) return out;
  // g = h Psi(tau) (Phi_x - I); h Psi(tau) is the theta row of the augmented Phi.
  Matrix PhiMinusI = Pa.topLeftCorner(n, n);
  PhiMinusI.diagonal().array() -= 1.0;
  const Eigen::RowVectorXd g = Pa.row(n).head(n) * PhiMinusI;
  double scale = 0.0;
  const double s = Quadratic(g, split.P_inf, &scale);
  if (split.marginal > 0) {
    const double f0 = Quadratic(g, split.Pm0, &scale);
    for (double t : {tau, 64.0 * tau}) {
      const DiscretizationSummary dm = Discretize(Aaug.topLeftCorner(n, n), split.Wm, t);
      const Matrix Pm = dm.Phi * split.Pm0 * dm.Phi.transpose() + dm.Qd;
      double sc = 0.0;
      const double ft = Quadratic(g, Pm, &sc);
      const double floor = 1e3 * std::numeric_limits<double>::epsilon() * (scale + sc);
      if (!std::isfinite(ft) ||
          std::abs(ft - f0) > options.tolerance * (std::abs(s) + var_noise) + floor)
        return out;
    }
  }
  out.avar = (s + var_noise) / (2.0 * tau * tau);
  out.converged = std::isfinite(out.avar);
  if (!out.converged) out.avar = std::numeric_limits<double>::quiet_NaN();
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
  ModeSplit split;
  if (n > 0) split = SplitModes(model.F, Wa.topLeftCorner(n, n), P0);

  AllanTheorySummary out;
  out.tau = tau;
  std::vector<PointResult> points(tau.size());
  internal::WithThreads(options.num_threads, [&] {
    tbb::parallel_for(size_t{0}, tau.size(), [&](size_t i) {
      if (CancellationRequested()) return;
      points[i] = AllanAt(A, Wa, split, tau[i], options);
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
    // (A model of white noise alone has no states: H is 1 x 0, and Eigen's row() of an empty
    // matrix offsets a null pointer.)
    if (model.num_states() > 0) h = model.H.row(k).transpose();
    r = model.R.rows() > k ? model.R(k, k) : 0.0;
  } else if (const auto i = model.states.Find(output)) {
    h(*i) = 1.0;
  } else {
    throw InputError("Allan variance: the model has no output or state named '" + output + "'");
  }
  return TheoreticalAllanVariance(model, P0, h, r, tau, options);
}

}  // namespace covprop
