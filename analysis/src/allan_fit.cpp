#include "covprop/analysis/allan_fit.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Dense>

#include "covprop/analysis/allan_data.hpp"
#include "covprop/core/error.hpp"
#include "covprop/models/shaping_filters.hpp"

namespace covprop {
namespace {

// 1 - (3 - 4 e^-a + e^-2a) / (2a), by its series where the closed form cancels.
double GaussMarkovShape(double a) {
  if (a >= 1.0) return 1.0 - (3.0 - 4.0 * std::exp(-a) + std::exp(-2.0 * a)) / (2.0 * a);
  double sum = 0.0, fact = 2.0, pw = a;  // k = 2: a^(k-1) = a, k! = 2
  for (int k = 3; k < 60; ++k) {
    fact *= k;
    pw *= a;
    const double term = ((k % 2 == 0) ? 1.0 : -1.0) * (std::ldexp(1.0, k) - 4.0) * pw / (2.0 * fact);
    sum -= term;
    if (std::abs(term) < 1e-18 * std::abs(sum)) break;
  }
  return sum;
}

// Digamma and trigamma for x > 0: recurrence up to x >= 12, then the asymptotic series.
double Digamma(double x) {
  double r = 0.0;
  for (; x < 12.0; x += 1.0) r -= 1.0 / x;
  const double z = 1.0 / (x * x);
  return r + std::log(x) - 0.5 / x -
         z * (1.0 / 12 - z * (1.0 / 120 - z * (1.0 / 252 - z * (1.0 / 240 - z * (1.0 / 132)))));
}

double Trigamma(double x) {
  double r = 0.0;
  for (; x < 12.0; x += 1.0) r += 1.0 / (x * x);
  const double z = 1.0 / (x * x);
  return r + 1.0 / x + 0.5 * z +
         z / x * (1.0 / 6 - z * (1.0 / 30 - z * (1.0 / 42 - z * (1.0 / 30 - z * (5.0 / 66)))));
}

int ParameterCount(AllanTerm::Kind k) { return k == AllanTerm::Kind::kGaussMarkov ? 2 : 1; }

double TermVariance(const AllanTerm& t, double tau) {
  switch (t.kind) {
    case AllanTerm::Kind::kWhite: return t.value[0] / tau;
    case AllanTerm::Kind::kRateRandomWalk: return t.value[0] * tau / 3.0;
    case AllanTerm::Kind::kQuantization: return 3.0 * t.value[0] * t.value[0] / (tau * tau);
    case AllanTerm::Kind::kRamp: return t.value[0] * t.value[0] * tau * tau / 2.0;
    case AllanTerm::Kind::kGaussMarkov: {
      const double s = t.value[0], tc = t.value[1];
      return 2.0 * s * s * tc / tau * GaussMarkovShape(tau / tc);
    }
  }
  return 0.0;
}

}  // namespace

double AllanModelVariance(const std::vector<AllanTerm>& terms, double tau) {
  double v = 0.0;
  for (const AllanTerm& t : terms) v += TermVariance(t, tau);
  return v;
}

const char* ToString(AllanTerm::Kind kind) {
  switch (kind) {
    case AllanTerm::Kind::kWhite: return "white";
    case AllanTerm::Kind::kGaussMarkov: return "gm";
    case AllanTerm::Kind::kRateRandomWalk: return "rrw";
    case AllanTerm::Kind::kQuantization: return "quant";
    case AllanTerm::Kind::kRamp: return "ramp";
  }
  return "?";
}

std::vector<AllanTerm::Kind> ParseAllanModelKind(const std::string& text) {
  using K = AllanTerm::Kind;
  if (text == "gyro" || text == "accel") return {K::kWhite, K::kGaussMarkov, K::kRateRandomWalk};
  if (text == "gyro+quant" || text == "accel+quant")
    return {K::kWhite, K::kGaussMarkov, K::kRateRandomWalk, K::kQuantization};
  std::vector<K> kinds;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item == "white") kinds.push_back(K::kWhite);
    else if (item.rfind("gm", 0) == 0 && item.find_first_not_of("0123456789", 2) == std::string::npos)
      kinds.push_back(K::kGaussMarkov);
    else if (item == "rrw") kinds.push_back(K::kRateRandomWalk);
    else if (item == "quant") kinds.push_back(K::kQuantization);
    else if (item == "ramp") kinds.push_back(K::kRamp);
    else
      throw InputError("model kind '" + text + "': unknown term '" + item +
                       "' (white, gm, gm2, rrw, quant, ramp; presets gyro, accel, gyro+quant)");
  }
  if (kinds.empty()) throw InputError("model kind: no terms");
  for (K k : kinds)
    if (k != K::kGaussMarkov && std::count(kinds.begin(), kinds.end(), k) > 1)
      throw InputError(std::string("model kind: term '") + ToString(k) + "' given twice");
  if (std::count(kinds.begin(), kinds.end(), K::kGaussMarkov) > 3)
    throw InputError("model kind: at most 3 Gauss–Markov terms");
  return kinds;
}

bool AllanFitOptions::IsValid(std::string* error) const {
  if (max_iterations < 1) {
    if (error) *error = "max_iterations must be >= 1";
    return false;
  }
  if (!(std::isfinite(interval_z) && interval_z >= 0.0)) {
    if (error) *error = "interval_z must be finite and >= 0";
    return false;
  }
  return true;
}

namespace {

using K = AllanTerm::Kind;

struct Problem {
  // Data (bias-corrected, see FitAllanModel) and weights 1 / sd(ln chi^2_edf).
  std::vector<double> tau, avar, w;
  std::vector<K> kinds;
  // Generalized least squares: the inverse Cholesky factor of the residuals' covariance
  // (empty: independent points with weights w).
  Eigen::MatrixXd whiten;
  // Box on the log-parameters (Gauss–Markov correlation times: the data's tau range; a time
  // below the first tau looks like white noise, above the last like a rate random walk, so
  // neither is identifiable; see docs/allan.md#fit). Empty: none.
  std::vector<double> lo, hi;
};

double Clamp(const Problem& p, Eigen::Index j, double x) {
  return p.lo.empty() ? x : std::clamp(x, p.lo[j], p.hi[j]);
}

// Terms from log-parameters u (layout: the kinds' parameters in order) with `fixed_zero`
// linear parameters pinned at 0.
std::vector<AllanTerm> Unpack(const Problem& p, const Eigen::VectorXd& u,
                              const std::vector<bool>& zero) {
  std::vector<AllanTerm> terms;
  Eigen::Index j = 0;
  for (size_t t = 0; t < p.kinds.size(); ++t) {
    AllanTerm term{p.kinds[t], {}, {}, {}, {}};
    for (int k = 0; k < ParameterCount(p.kinds[t]); ++k, ++j)
      term.value.push_back(zero[j] ? 0.0 : std::exp(u(j)));
    terms.push_back(term);
  }
  return terms;
}

Eigen::VectorXd Residuals(const Problem& p, const Eigen::VectorXd& u, const std::vector<bool>& z) {
  const std::vector<AllanTerm> terms = Unpack(p, u, z);
  Eigen::VectorXd r(p.tau.size());
  for (size_t i = 0; i < p.tau.size(); ++i)
    r(i) = std::log(AllanModelVariance(terms, p.tau[i])) - std::log(p.avar[i]);
  if (p.whiten.size() > 0) return p.whiten.triangularView<Eigen::Lower>() * r;
  for (size_t i = 0; i < p.tau.size(); ++i) r(i) *= p.w[i];
  return r;
}

// Start: for each Gauss–Markov time from the data's tau grid, the best non-negative linear
// fit of the other amplitudes on the relative residual (every subset of free amplitudes).
void StartingPoint(const Problem& p, Eigen::VectorXd* u, std::vector<bool>* zero) {
  const size_t n = p.tau.size();
  std::vector<int> gm;
  for (size_t t = 0; t < p.kinds.size(); ++t)
    if (p.kinds[t] == K::kGaussMarkov) gm.push_back(static_cast<int>(t));
  std::vector<double> cand;
  for (size_t i = 0; i < n; i += std::max<size_t>(1, n / 24)) cand.push_back(p.tau[i] / 1.89);
  const size_t combos = static_cast<size_t>(std::pow(cand.size(), gm.size()));
  const int nt = static_cast<int>(p.kinds.size());
  double best = std::numeric_limits<double>::infinity();
  for (size_t c = 0; c < combos; ++c) {
    std::vector<double> tc(gm.size());
    size_t code = c;
    bool ordered = true;
    for (size_t g = 0; g < gm.size(); ++g) {
      tc[g] = cand[code % cand.size()];
      code /= cand.size();
      if (g > 0 && !(tc[g] > tc[g - 1])) ordered = false;
    }
    if (!ordered) continue;
    // Basis: each term's variance with unit amplitude (sigma^2, q, Q^2, R^2 = 1).
    Eigen::MatrixXd D(n, nt);
    for (int t = 0, g = 0; t < nt; ++t) {
      AllanTerm unit{p.kinds[t], {1.0}, {}, {}, {}};
      if (p.kinds[t] == K::kGaussMarkov) unit.value = {1.0, tc[g++]};
      for (size_t i = 0; i < n; ++i) D(i, t) = p.w[i] * TermVariance(unit, p.tau[i]) / p.avar[i];
    }
    const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(p.w.data(), n);
    for (int mask = 1; mask < (1 << nt); ++mask) {
      std::vector<int> cols;
      for (int t = 0; t < nt; ++t)
        if (mask & (1 << t)) cols.push_back(t);
      Eigen::MatrixXd A(n, cols.size());
      for (size_t k = 0; k < cols.size(); ++k) A.col(k) = D.col(cols[k]);
      const Eigen::VectorXd x = A.colPivHouseholderQr().solve(y);
      if (!x.allFinite() || (x.array() <= 0.0).any()) continue;
      const double cost = (A * x - y).squaredNorm();
      if (cost < best) {
        best = cost;
        u->resize(0);
        std::vector<double> uu;
        zero->clear();
        for (int t = 0, g = 0, k = 0; t < nt; ++t) {
          const bool on = mask & (1 << t);
          const double amp = on ? x(k++) : 1.0;
          const bool sq = p.kinds[t] != K::kWhite && p.kinds[t] != K::kRateRandomWalk;
          uu.push_back(std::log(sq ? std::sqrt(amp) : amp));
          zero->push_back(!on);
          if (p.kinds[t] == K::kGaussMarkov) {
            uu.push_back(std::log(tc[g++]));
            zero->push_back(!on);
          }
        }
        *u = Eigen::Map<Eigen::VectorXd>(uu.data(), uu.size());
      }
    }
  }
}

// Central-difference Jacobian of the residuals in the free log-parameters.
Eigen::MatrixXd Jacobian(const Problem& p, const Eigen::VectorXd& x, const std::vector<bool>& zero,
                         const std::vector<Eigen::Index>& free) {
  Eigen::MatrixXd J(p.tau.size(), free.size());
  for (size_t k = 0; k < free.size(); ++k) {
    Eigen::VectorXd a = x, b = x;
    a(free[k]) += 1e-6;
    b(free[k]) -= 1e-6;
    J.col(k) = (Residuals(p, a, zero) - Residuals(p, b, zero)) / 2e-6;
  }
  return J;
}

struct LmResult {
  Eigen::VectorXd u;
  double cost = std::numeric_limits<double>::infinity();
  int iterations = 0;
  bool converged = false;
};

// Levenberg–Marquardt on the free log-parameters from u (all but the zero ones and `fixed`).
LmResult Minimize(const Problem& p, const Eigen::VectorXd& u0, const std::vector<bool>& zero,
                  int max_iterations, Eigen::Index fixed = -1) {
  std::vector<Eigen::Index> free;
  for (Eigen::Index j = 0; j < u0.size(); ++j)
    if (!zero[j] && j != fixed) free.push_back(j);
  LmResult out;
  out.u = u0;
  for (Eigen::Index j : free) out.u(j) = Clamp(p, j, out.u(j));
  Eigen::VectorXd r = Residuals(p, out.u, zero);
  out.cost = r.allFinite() ? r.squaredNorm() : std::numeric_limits<double>::infinity();
  double lambda = 1e-3;
  for (out.iterations = 0; out.iterations < max_iterations; ++out.iterations) {
    const Eigen::MatrixXd J = Jacobian(p, out.u, zero, free);
    const Eigen::MatrixXd JtJ = J.transpose() * J;
    Eigen::VectorXd g = J.transpose() * r;
    // Projected steps: a parameter on its box's edge whose descent points out of the box is
    // held there (else the clamped step never shrinks and the iteration never converges).
    std::vector<bool> held(free.size(), false);
    for (size_t k = 0; k < free.size() && !p.lo.empty(); ++k) {
      const double x = out.u(free[k]);
      held[k] = (x <= p.lo[free[k]] && g(k) > 0.0) || (x >= p.hi[free[k]] && g(k) < 0.0);
      if (held[k]) g(k) = 0.0;
    }
    bool improved = false;
    for (int tries = 0; tries < 30 && !improved; ++tries) {
      Eigen::MatrixXd A = JtJ;
      A.diagonal() += lambda * JtJ.diagonal().cwiseMax(1e-12);
      for (size_t k = 0; k < free.size(); ++k)
        if (held[k]) {
          A.row(k).setZero();
          A.col(k).setZero();
          A(k, k) = 1.0;
        }
      const Eigen::VectorXd step = A.ldlt().solve(-g);
      Eigen::VectorXd trial = out.u;
      for (size_t k = 0; k < free.size(); ++k)
        trial(free[k]) = Clamp(p, free[k], trial(free[k]) + step(k));
      const Eigen::VectorXd rt = Residuals(p, trial, zero);
      const double ct = rt.allFinite() ? rt.squaredNorm() : std::numeric_limits<double>::infinity();
      if (ct < out.cost) {
        improved = true;
        out.converged = out.cost - ct <= 1e-12 * out.cost || (trial - out.u).norm() < 1e-10;
        out.u = trial;
        r = rt;
        out.cost = ct;
        lambda = std::max(lambda / 10.0, 1e-12);
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) out.converged = true;  // no descent left: a minimum to working precision
    if (out.converged) break;
  }
  return out;
}

// ln of the amplitude (q, sigma, Q or R) at which `term` alone equals the data at some tau.
double ReferenceLogAmplitude(const Problem& p, const AllanTerm& term) {
  AllanTerm unit{term.kind, {1.0}, {}, {}, {}};
  if (term.kind == K::kGaussMarkov) unit.value = {1.0, term.value.at(1) > 0.0 ? term.value[1] : 1.0};
  double amp = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < p.tau.size(); ++i) amp = std::min(amp, p.avar[i] / TermVariance(unit, p.tau[i]));
  const bool sq = term.kind != K::kWhite && term.kind != K::kRateRandomWalk;
  return std::log(sq ? std::sqrt(amp) : amp);
}

// Profile-likelihood interval of log-parameter j: where the cost minimized over the other
// parameters, with u(j) held, reaches `level`. The parameter's term is switched on (a term the
// fit left out is profiled from zero amplitude). Each side: doubling steps out of the fit
// until the level is crossed, then bisection in the log; a side that stays below the level
// for 30 e-folds is open (amplitude 0 or +inf).
void ProfileInterval(const Problem& p, const Eigen::VectorXd& u_hat, std::vector<bool> zero,
                     Eigen::Index j, Eigen::Index term_first, int term_count, double level,
                     double step, int max_iterations, bool open_below, double* lo, double* hi) {
  for (int k = 0; k < term_count; ++k) zero[term_first + k] = false;
  if (open_below) *lo = 0.0;
  constexpr double kSpan = 30.0;
  // The profile's minimum over the other parameters at u(j) = x: warm-started along the path,
  // and, where that lands above the level, also from the fit itself (a warm start far from the
  // path's minimum could collapse a Gauss–Markov term and overstate the cost, which made the
  // interval too narrow); the lower cost counts.
  auto cost = [&](double x, Eigen::VectorXd* warm) {
    Eigen::VectorXd u = *warm;
    u(j) = x;
    LmResult r = Minimize(p, u, zero, std::min(max_iterations, 40), j);
    if (!(r.cost <= level)) {
      u = u_hat;
      u(j) = x;
      LmResult cold = Minimize(p, u, zero, std::min(max_iterations, 40), j);
      if (cold.cost < r.cost) r = cold;
    }
    if (std::isfinite(r.cost)) *warm = r.u;
    return r.cost;
  };
  // A bounded parameter (a correlation time) is profiled inside its box only: a side still
  // below the level at the box's edge ends there.
  const double box_lo = p.lo.empty() ? -std::numeric_limits<double>::infinity() : p.lo[j];
  const double box_hi = p.lo.empty() ? std::numeric_limits<double>::infinity() : p.hi[j];
  for (int side = open_below ? 1 : -1; side <= 1; side += 2) {
    Eigen::VectorXd warm = u_hat;
    double inside = u_hat(j), d = std::isfinite(step) ? std::max(step, 0.05) : 0.5, outside = NAN;
    bool at_edge = false;
    while (std::abs(inside + side * d - u_hat(j)) <= kSpan && !at_edge) {
      double x = inside + side * d;
      if (x <= box_lo || x >= box_hi) {
        x = std::clamp(x, box_lo, box_hi);
        at_edge = true;
      }
      const double cx = cost(x, &warm);
      if (cx > level) {
        outside = x;
        break;
      }
      inside = x;
      d *= 2.0;
    }
    double bound;
    if (std::isnan(outside)) {
      // An amplitude's box has a floor only (where the term is invisible): reaching it open
      // means the data allow the term to vanish.
      const bool amplitude_floor = at_edge && side < 0 && !std::isfinite(box_hi);
      bound = at_edge && !amplitude_floor
                  ? std::exp(inside)
                  : (side < 0 ? 0.0 : std::numeric_limits<double>::infinity());
    } else {
      for (int it = 0; it < 10; ++it) {  // the bound to ~1 % of the last step
        const double mid = 0.5 * (inside + outside);
        Eigen::VectorXd w = warm;
        if (cost(mid, &w) > level) {
          outside = mid;
        } else {
          inside = mid;
          warm = w;
        }
      }
      bound = std::exp(0.5 * (inside + outside));
    }
    (side < 0 ? *lo : *hi) = bound;
  }
}

}  // namespace

AllanFitSummary FitAllanModel(const AllanDataSummary& data, int axis,
                              const std::vector<AllanTerm::Kind>& kinds,
                              const AllanFitOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw InputError("AllanFitOptions: " + why);
  if (axis < 0 || axis >= static_cast<int>(data.avar.size()))
    throw InputError("Allan fit: no axis " + std::to_string(axis));
  if (kinds.empty()) throw InputError("Allan fit: no terms");
  Problem p;
  p.kinds = kinds;
  // ln(AVAR estimate / AVAR) is ln(chi^2_nu / nu): mean psi(nu/2) + ln(2/nu), variance
  // psi'(nu/2). The mean is removed from the data (at the few-dof largest tau it is -0.3 to
  // -0.6, which biased the rate random walk low) and the weight is 1 / sqrt(psi'(nu/2)).
  for (size_t i = 0; i < data.tau.size(); ++i)
    if (data.avar[axis][i] > 0.0 && std::isfinite(data.avar[axis][i]) &&
        data.edf[axis][i] > 0.0) {
      const double half = 0.5 * data.edf[axis][i];
      p.tau.push_back(data.tau[i]);
      p.avar.push_back(data.avar[axis][i] * std::exp(-(Digamma(half) - std::log(half))));
      p.w.push_back(1.0 / std::sqrt(Trigamma(half)));
    }
  int np = 0;
  for (K k : kinds) np += ParameterCount(k);
  if (!p.tau.empty()) {
    p.lo.assign(np, -std::numeric_limits<double>::infinity());
    p.hi.assign(np, std::numeric_limits<double>::infinity());
    for (size_t t = 0, j = 0; t < kinds.size(); j += ParameterCount(kinds[t]), ++t)
      if (kinds[t] == K::kGaussMarkov) {
        p.lo[j + 1] = std::log(p.tau.front());
        p.hi[j + 1] = std::log(p.tau.back());
      }
    // Amplitudes: a floor e^-15 (3e-7) below the amplitude at which the term alone would reach
    // the data somewhere (for a Gauss–Markov term, at its most visible correlation time in the
    // box). Below it a term is invisible (the resolution test reports it fitted 0), and a
    // log-amplitude free to run to -400 had no gradient left: the profiles of the other
    // parameters could no longer revive it, which made their intervals too narrow.
    for (size_t t = 0, j = 0; t < kinds.size(); j += ParameterCount(kinds[t]), ++t) {
      AllanTerm probe{kinds[t], {1.0, 1.0}, {}, {}, {}};
      double floor = std::numeric_limits<double>::infinity();
      for (double tc : p.tau) {
        probe.value[1] = tc;
        floor = std::min(floor, ReferenceLogAmplitude(p, probe) - 15.0);
      }
      p.lo[j] = floor;
    }
  }
  if (static_cast<int>(p.tau.size()) < np + 1)
    throw InputError("Allan fit: " + std::to_string(p.tau.size()) + " usable points for " +
                     std::to_string(np) + " parameters (need at least one more point)");
  AllanFitSummary out;
  Eigen::VectorXd u;
  std::vector<bool> zero;
  StartingPoint(p, &u, &zero);
  if (u.size() != np) {
    out.status = Status::kNumericalFailure;
    out.message = "no positive starting point for the terms";
    return out;
  }
  // A term the start left out may still belong: also start with every term on, each left-out
  // amplitude at a tenth of the data where it matters most, and keep the better minimum.
  LmResult fit = Minimize(p, u, zero, options.max_iterations);
  if (std::find(zero.begin(), zero.end(), true) != zero.end()) {
    Eigen::VectorXd v = u;
    for (size_t t = 0, j = 0; t < p.kinds.size(); j += ParameterCount(p.kinds[t]), ++t) {
      if (!zero[j]) continue;
      AllanTerm unit{p.kinds[t], {1.0}, {}, {}, {}};
      if (p.kinds[t] == K::kGaussMarkov) unit.value = {1.0, std::exp(u(j + 1))};
      double amp = std::numeric_limits<double>::infinity();
      for (size_t i = 0; i < p.tau.size(); ++i)
        amp = std::min(amp, 0.1 * p.avar[i] / TermVariance(unit, p.tau[i]));
      const bool sq = p.kinds[t] != K::kWhite && p.kinds[t] != K::kRateRandomWalk;
      v(j) = std::log(sq ? std::sqrt(amp) : amp);
    }
    const std::vector<bool> all_on(zero.size(), false);
    LmResult other = Minimize(p, v, all_on, options.max_iterations);
    if (other.cost < fit.cost) {
      fit = other;
      zero = all_on;
    }
  }
  u = fit.u;
  std::vector<Eigen::Index> free;
  for (Eigen::Index j = 0; j < np; ++j)
    if (!zero[j]) free.push_back(j);
  // Neighbouring tau points are correlated (overlapping windows, shared spectrum): two passes
  // of generalized least squares with the correlation of the fitted model's estimates
  // (AllanEstimateCovariance) and the variances psi'(nu/2) above.
  if (options.correlated && data.samples > 0 && data.sample_period > 0.0) {
    for (int pass = 0; pass < 2; ++pass) {
      Matrix S;
      try {
        // Only the terms that are on: a term fitted 0 (sigma and tau_c 0) has no spectrum, and
        // its 0/0 made the matrix NaN, the cost infinite and the fit a "success" with chi2 inf.
        std::vector<AllanTerm> on;
        for (const AllanTerm& t : Unpack(p, u, zero))
          if (t.value[0] > 0.0) on.push_back(t);
        S = AllanEstimateCovariance(on, p.tau, data.sample_period, data.samples);
      } catch (const InputError&) {
        out.warnings.push_back("no correlation model for these terms; points taken as independent");
        break;
      }
      if (!S.allFinite()) {
        out.warnings.push_back("correlation of the tau points not finite; ignored");
        p.whiten.resize(0, 0);
        break;
      }
      const Eigen::VectorXd d = S.diagonal().cwiseSqrt();
      Matrix C(S.rows(), S.cols());
      for (Eigen::Index i = 0; i < S.rows(); ++i)
        for (Eigen::Index j = 0; j < S.cols(); ++j)
          C(i, j) = (i == j ? 1.0 : S(i, j) / (d(i) * d(j))) / (p.w[i] * p.w[j]);
      Eigen::LLT<Matrix> llt(C);
      if (llt.info() != Eigen::Success) {
        out.warnings.push_back("correlation of the tau points not positive definite; ignored");
        p.whiten.resize(0, 0);
        break;
      }
      p.whiten = llt.matrixL().solve(Matrix::Identity(C.rows(), C.cols()));
      fit = Minimize(p, u, zero, options.max_iterations);
      u = fit.u;
    }
  }
  // Derivatives of ln(model) itself (for the resolution test below), after the weighted
  // passes (a term they drive to its floor is then seen as not resolved).
  const Eigen::MatrixXd J_log = [&] {
    Problem raw = p;
    raw.w.assign(p.w.size(), 1.0);
    raw.whiten.resize(0, 0);
    return Jacobian(raw, u, zero, free);
  }();
  out.iterations = fit.iterations;
  const bool converged = fit.converged;
  const double cost = fit.cost;
  // Uncertainties from the Gauss–Newton covariance of the log-parameters.
  out.chi2 = cost;
  out.dof = static_cast<int>(p.tau.size()) - static_cast<int>(free.size());
  out.reduced_chi2 = out.dof > 0 ? cost / out.dof : std::numeric_limits<double>::quiet_NaN();
  const Eigen::MatrixXd J = Jacobian(p, u, zero, free);
  // A free parameter that moves the model by less than 1e-6 of itself at every tau (an
  // amplitude driven towards 0) is not resolved: the pseudo-inverse would report it exact.
  std::vector<bool> resolved(free.size(), true);
  for (size_t k = 0; k < free.size(); ++k) {
    double most = 0.0;
    for (Eigen::Index i = 0; i < J_log.rows(); ++i) most = std::max(most, std::abs(J_log(i, k)));
    resolved[k] = most >= 1e-6;
  }
  Eigen::MatrixXd C = (J.transpose() * J).completeOrthogonalDecomposition().pseudoInverse();
  if (options.scale_by_chi2 && out.dof > 0) C *= std::max(1.0, out.reduced_chi2);
  out.terms = Unpack(p, u, zero);
  for (size_t t = 0, j = 0; t < out.terms.size(); j += ParameterCount(p.kinds[t]), ++t)
    if (p.kinds[t] == K::kGaussMarkov && !zero[j] &&
        (u(j + 1) <= p.lo[j + 1] + 1e-9 || u(j + 1) >= p.hi[j + 1] - 1e-9))
      out.warnings.push_back(
          "Gauss–Markov correlation time at the edge of the data's tau range (not identifiable "
          "beyond it: shorter looks like white noise, longer like a rate random walk)");
  for (size_t t = 0, j = 0; t < out.terms.size(); ++t) {
    bool unresolved = false;
    for (size_t k = 0; k < out.terms[t].value.size(); ++k, ++j) {
      const auto it = std::find(free.begin(), free.end(), static_cast<Eigen::Index>(j));
      const bool ok = it != free.end() && resolved[it - free.begin()];
      const double sd = ok ? std::sqrt(C(it - free.begin(), it - free.begin()))
                           : std::numeric_limits<double>::quiet_NaN();
      out.terms[t].uncertainty.push_back(out.terms[t].value[k] * sd);
      if (k == 0 && !ok) unresolved = true;
    }
    if (unresolved) {
      out.terms[t].value[0] = 0.0;
      out.warnings.push_back(std::string("term '") + ToString(out.terms[t].kind) +
                             "' is not resolved by the data (fitted 0)");
    }
  }
  // Profile-likelihood intervals (the linearized sd misstates a skewed or barely resolved
  // parameter, and says nothing about one fitted 0).
  out.interval_z = options.interval_z;
  const double level =
      cost + options.interval_z * options.interval_z *
                 (options.scale_by_chi2 && out.dof > 0 ? std::max(1.0, out.reduced_chi2) : 1.0);
  for (size_t t = 0, j = 0; t < out.terms.size(); ++t) {
    const int count = ParameterCount(out.terms[t].kind);
    for (int k = 0; k < count; ++k) {
      double lo = NAN, hi = NAN;
      if (options.interval_z > 0.0 && out.terms[t].kind == K::kGaussMarkov && k == 1 &&
          out.terms[t].lower.at(0) == 0.0) {
        // The data allow the term to vanish, and with sigma -> 0 any correlation time fits as
        // well: the interval is the whole identifiable range, the data's tau range.
        lo = std::exp(p.lo[j + 1]);
        hi = std::exp(p.hi[j + 1]);
      } else if (options.interval_z > 0.0) {
        const auto it = std::find(free.begin(), free.end(), static_cast<Eigen::Index>(j + k));
        const double sd = it != free.end() && resolved[it - free.begin()]
                              ? std::sqrt(C(it - free.begin(), it - free.begin()))
                              : 1.0;
        // An amplitude fitted 0 or driven towards it: profiled from 1e-4 of the amplitude at
        // which the term alone would reach the data somewhere.
        Eigen::VectorXd start = u;
        for (Eigen::Index i = 0; i < start.size(); ++i) start(i) = Clamp(p, i, start(i));
        const bool vanishing = k == 0 && (zero[j] || it == free.end() || !resolved[it - free.begin()]);
        if (vanishing)
          start(j) = ReferenceLogAmplitude(p, out.terms[t]) - 9.0;
        ProfileInterval(p, start, zero, static_cast<Eigen::Index>(j + k),
                        static_cast<Eigen::Index>(j), count, level, 0.5 * sd,
                        options.max_iterations, vanishing, &lo, &hi);
      }
      out.terms[t].lower.push_back(lo);
      out.terms[t].upper.push_back(hi);
    }
    j += count;
  }
  size_t inside = 0;
  for (size_t i = 0; i < data.tau.size(); ++i) {
    const double v = AllanModelVariance(out.terms, data.tau[i]);
    out.avar.push_back(v);
    if (v >= data.lower[axis][i] && v <= data.upper[axis][i]) ++inside;
  }
  out.inside_fraction = data.tau.empty() ? 0.0 : static_cast<double>(inside) / data.tau.size();
  if (!std::isfinite(cost)) {
    out.status = Status::kNumericalFailure;
    out.message = "the fitted model's cost is not finite";
  } else if (!converged) {
    out.status = Status::kNotConverged;
    out.message = "Levenberg–Marquardt did not converge in " + std::to_string(options.max_iterations) +
                  " iterations";
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace covprop
