#include "covprop/analysis/monte_carlo.hpp"
#include "covprop/core/error.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "covprop/core/cancel.hpp"
#include "covprop/core/internal/threads.hpp"
#include "covprop/core/internal/symmetric.hpp"
#include "covprop/core/internal/validation.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/models/measurements.hpp"
#include "covprop/solvers/discretization.hpp"

namespace covprop {
namespace {

__extension__ typedef __int128 Int128;
__extension__ typedef unsigned __int128 UInt128;

Int128 ToInt128(const ExactSum& s) {
  return static_cast<Int128>((static_cast<UInt128>(static_cast<std::uint64_t>(s.hi))
                              << 64) |
                             s.lo);
}

void FromInt128(Int128 v, ExactSum* s) {
  const auto u = static_cast<UInt128>(v);
  s->lo = static_cast<std::uint64_t>(u);
  s->hi = static_cast<std::int64_t>(static_cast<std::uint64_t>(u >> 64));
}

// Standard normal draws for one run: 53-bit uniforms from mt19937_64 through Box–Muller. Own
// transform (not std::normal_distribution) so the numbers do not depend on the C++ library.
class NormalStream {
 public:
  explicit NormalStream(std::uint64_t seed) : engine_(seed) {}
  double Next() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    // u1 in (0, 1): never 0, so the log is finite.
    const double u1 = (static_cast<double>(engine_() >> 11) + 0.5) * 0x1.0p-53;
    const double u2 = static_cast<double>(engine_() >> 11) * 0x1.0p-53;
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double angle = 6.283185307179586476925 * u2;
    spare_ = r * std::sin(angle);
    have_spare_ = true;
    return r * std::cos(angle);
  }
  void Fill(Vector* v) {
    for (Eigen::Index i = 0; i < v->size(); ++i) (*v)(i) = Next();
  }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool have_spare_ = false;
};

std::uint64_t RunSeed(std::uint64_t seed, long long run) {
  // Two rounds so that nearby (seed, run) pairs give unrelated engine seeds.
  return SplitMix64(SplitMix64(seed) ^ SplitMix64(0x9E3779B97F4A7C15ULL +
                                                 static_cast<std::uint64_t>(run)));
}

}  // namespace

bool MonteCarloOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!std::isfinite(dt) || dt <= 0)
    return fail("dt must be a finite number > 0, got " + std::to_string(dt));
  if (!std::isfinite(duration) || duration < 0)
    return fail("duration must be a finite number >= 0, got " + std::to_string(duration));
  if (duration / dt > 1e9) return fail("duration / dt is above 1e9 steps");
  if (runs < 1) return fail("runs must be >= 1, got " + std::to_string(runs));
  if (runs > (1LL << 40)) return fail("runs must be <= 2^40, got " + std::to_string(runs));
  if (first_run < 0 || first_run > (1LL << 50))
    return fail("first_run must be in [0, 2^50], got " + std::to_string(first_run));
  if (record_every < 1)
    return fail("record_every must be >= 1, got " + std::to_string(record_every));
  if (!(confidence > 0 && confidence < 1))
    return fail("confidence must be in (0, 1), got " + std::to_string(confidence));
  if (!(rank_tolerance >= 0 && rank_tolerance < 1))
    return fail("rank_tolerance must be in [0, 1)");
  if (!std::isfinite(measurement_noise_scale) || !(measurement_noise_scale > 0))
    return fail("measurement_noise_scale must be a finite number > 0, got " +
                std::to_string(measurement_noise_scale));
  return internal::ValidThreadCount(num_threads, error);
}

namespace {

// Model, P0 and options checked; the discrete model. Throws covprop::InputError.
struct Prepared {
  Matrix Phi, Qd, P0;
  long long steps = 0;
  std::vector<long long> record_steps;
  // The Kalman filter's updates (SimulateFilter): (step, measurement), by step then file order.
  const std::vector<MeasurementSpec>* measurements = nullptr;
  std::vector<std::pair<long long, size_t>> events;
  std::vector<Matrix> H, R_root;  // per measurement: dense H, a square root of R
  Status status = Status::kSuccess;
  std::string message;
  std::vector<std::string> warnings;
};

// The epochs start + j period <= stop (and <= the duration) of every measurement outside its
// outages, which must lie on the dt grid (1e-9 relative); throws covprop::InputError.
void AddUpdateEvents(const std::vector<MeasurementSpec>& measurements, double dt, Prepared* p) {
  const Eigen::Index n = p->Phi.rows();
  p->measurements = &measurements;
  double cells = 0;
  for (size_t i = 0; i < measurements.size(); ++i) {
    const MeasurementSpec& m = measurements[i];
    const MeasurementSchedule& sc = m.schedule;
    // The periodic epochs, then the explicit times (an epoch both give is taken once).
    std::vector<long long> periodic;  // increasing
    long long last_extra = -1;
    auto add = [&](double t, bool extra) {
      const double ratio = t / dt;
      const long long step = std::llround(ratio);
      if (std::abs(ratio - static_cast<double>(step)) > 1e-9 * std::max(1.0, ratio))
        throw InputError("measurement '" + m.name + "': epoch t = " + std::to_string(t) +
                         " s is not a whole number of dt steps");
      if (extra) {
        if (step == last_extra || std::binary_search(periodic.begin(), periodic.end(), step))
          return;
        last_extra = step;
      } else {
        periodic.push_back(step);
      }
      if (sc.InOutage(t)) return;
      p->events.push_back({step, i});
      cells += static_cast<double>(n) * static_cast<double>(m.size());
      if (cells > static_cast<double>(1 << 26))
        throw InputError("the Kalman gains of all update epochs need too much memory: simulate "
                         "a shorter duration");
    };
    const double end = static_cast<double>(p->steps) * dt * (1 + 1e-12);
    for (long long j = 0; sc.period > 0; ++j) {
      const double t = sc.start + static_cast<double>(j) * sc.period;
      if (t > sc.stop || t > end) break;
      add(t, false);
    }
    for (const double t : sc.times) {
      if (t > sc.stop || t > end) break;
      add(t, true);
    }
    p->H.push_back(m.DenseH(n));
    p->R_root.push_back(PsdSquareRoot(m.R, "R of measurement '" + m.name + "'"));
  }
  std::stable_sort(p->events.begin(), p->events.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
}

Prepared Prepare(const LinearModel& model, const Matrix& P0, const MonteCarloOptions& o,
                 bool need_runs, const std::vector<MeasurementSpec>* measurements = nullptr) {
  model.Validate();
  // Summarize() and SamplePath() ignore runs: check the rest.
  MonteCarloOptions checked = o;
  if (!need_runs) checked.runs = 1;
  std::string why;
  if (!checked.IsValid(&why)) throw InputError("MonteCarloOptions: " + why);
  const Eigen::Index n = model.num_states();
  if (n == 0) throw InputError("the model has no states");
  if (P0.rows() != n || P0.cols() != n)
    throw InputError("P0 is " + SizeText(P0) + " but the model has " +
                                std::to_string(n) + " states");
  RequireFinite(P0, "P0");
  const double scale = P0.cwiseAbs().maxCoeff();
  if ((P0 - P0.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
    throw InputError("P0 is not symmetric");
  Prepared p;
  p.P0 = P0;
  Symmetrize(&p.P0);
  const DiscretizationSummary d = Discretize(model, o.dt);
  for (const std::string& w : d.warnings) p.warnings.push_back(w);
  p.Phi = d.Phi;
  p.Qd = d.Qd;
  if (d.status != Status::kSuccess) {
    p.status = Status::kOverflow;
    p.message = "discretization failed: " + d.message;
  }
  p.steps = std::llround(o.duration / o.dt);
  for (long long k = 0; k <= p.steps; k += o.record_every) p.record_steps.push_back(k);
  if (p.record_steps.back() != p.steps) p.record_steps.push_back(p.steps);
  const double cells = static_cast<double>(p.record_steps.size()) * static_cast<double>(n) *
                       static_cast<double>(n);
  if (cells > static_cast<double>(1 << 26))
    throw InputError(std::to_string(p.record_steps.size()) + " recorded steps of " +
                                std::to_string(n) +
                                " states need too much memory: record fewer steps");
  if (measurements && !measurements->empty()) AddUpdateEvents(*measurements, o.dt, &p);
  return p;
}

// The propagated covariance at the recorded steps: P_ii and, when `whiten`, W with
// W W^T = P^+ (columns V_r / sqrt(lambda_r) over the numerically nonzero eigenvalues).
struct Reference {
  std::vector<Vector> variance;
  std::vector<Vector> scale;  // sqrt(P_ii), 1 where P_ii = 0
  std::vector<Matrix> whitening;
  std::vector<int> rank;
  std::vector<Matrix> gains;  // the filter's K of each update event (n x m)
  bool finite = true;
};

Reference Propagated(const Prepared& p, double rank_tolerance, bool whiten) {
  Reference ref;
  const Eigen::Index n = p.Phi.rows();
  Matrix P = p.P0, t(n, n);
  size_t next = 0, event = 0;
  for (long long k = 0; k <= p.steps && next < p.record_steps.size(); ++k) {
    if (k > 0) {
      t.noalias() = p.Phi * P;
      Matrix nextP = p.Qd;
      nextP.noalias() += t * p.Phi.transpose();
      Symmetrize(&nextP);
      P.swap(nextP);
    }
    // The filter's updates at step k: the optimal gain and the Joseph form (as the analysis).
    for (; event < p.events.size() && p.events[event].first == k; ++event) {
      const size_t m = p.events[event].second;
      const Matrix& H = p.H[m];
      const Matrix& R = (*p.measurements)[m].R;
      const Matrix U = P * H.transpose();
      Matrix S = H * U + R;
      Symmetrize(&S);
      const Eigen::LLT<Matrix> llt(S);
      if (llt.info() != Eigen::Success) {
        ref.finite = false;
        return ref;
      }
      Matrix K = llt.solve(U.transpose()).transpose();
      const Matrix A = Matrix::Identity(n, n) - K * H;
      t.noalias() = A * P;
      P.noalias() = t * A.transpose();
      P.noalias() += K * R * K.transpose();
      Symmetrize(&P);
      ref.gains.push_back(std::move(K));
    }
    if (k == p.record_steps[next]) {
      if (!P.allFinite()) {
        ref.finite = false;
        return ref;
      }
      Vector var = P.diagonal().cwiseMax(0.0);
      Vector s = var.cwiseSqrt();
      for (Eigen::Index i = 0; i < n; ++i)
        if (!(s(i) > 0)) s(i) = 1.0;
      Eigen::SelfAdjointEigenSolver<Matrix> eig(P);
      const Vector& lambda = eig.eigenvalues();
      const double top = lambda.cwiseAbs().maxCoeff();
      int r = 0;
      for (Eigen::Index i = 0; i < n; ++i)
        if (lambda(i) > rank_tolerance * top && lambda(i) > 0) ++r;
      if (whiten) {
        Matrix W(n, r);
        int c = 0;
        for (Eigen::Index i = 0; i < n; ++i)
          if (lambda(i) > rank_tolerance * top && lambda(i) > 0)
            W.col(c++) = eig.eigenvectors().col(i) / std::sqrt(lambda(i));
        ref.whitening.push_back(std::move(W));
      }
      ref.variance.push_back(std::move(var));
      ref.scale.push_back(std::move(s));
      ref.rank.push_back(r);
      ++next;
    }
  }
  return ref;
}

MonteCarloSums EmptySums(const Prepared& p, Eigen::Index n) {
  MonteCarloSums s;
  s.steps = p.record_steps;
  s.x.assign(p.record_steps.size(), std::vector<ExactSum>(static_cast<size_t>(n)));
  s.xx.assign(p.record_steps.size(), std::vector<ExactSum>(static_cast<size_t>(n)));
  s.nees.assign(p.record_steps.size(), ExactSum{});
  return s;
}

}  // namespace

std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

void ExactSum::Add(double x) {
  // Rounded onto the 2^-64 grid; exact integer addition from here on.
  const double scaled = std::nearbyint(std::ldexp(x, kFractionBits));
  FromInt128(ToInt128(*this) + static_cast<Int128>(scaled), this);
}

void ExactSum::Merge(const ExactSum& other) {
  FromInt128(ToInt128(*this) + ToInt128(other), this);
}

double ExactSum::Value() const {
  return std::ldexp(static_cast<double>(ToInt128(*this)), -kFractionBits);
}

void MonteCarloSums::Merge(const MonteCarloSums& other) {
  if (runs == 0 && steps.empty()) {
    *this = other;
    return;
  }
  if (other.steps != steps || other.x.size() != x.size() ||
      (!x.empty() && other.x[0].size() != x[0].size()))
    throw InputError("cannot merge Monte Carlo sums of different set-ups (steps or "
                                "states differ)");
  runs += other.runs;
  for (size_t r = 0; r < x.size(); ++r) {
    for (size_t i = 0; i < x[r].size(); ++i) {
      x[r][i].Merge(other.x[r][i]);
      xx[r][i].Merge(other.xx[r][i]);
    }
    nees[r].Merge(other.nees[r]);
  }
}

Matrix PsdSquareRoot(const Matrix& M, const std::string& name) {
  if (M.rows() != M.cols())
    throw InputError(name + " must be square, but it is " + SizeText(M));
  if (!M.allFinite()) throw InputError(name + " has a non-finite entry");
  const Eigen::Index n = M.rows();
  if (n == 0) return Matrix(0, 0);
  Matrix sym = M;
  Symmetrize(&sym);
  Eigen::LLT<Matrix> llt(sym);
  if (llt.info() == Eigen::Success) {
    const Matrix L = llt.matrixL();
    if (L.allFinite() && (L.diagonal().array() > 0).all()) return L;
  }
  Eigen::SelfAdjointEigenSolver<Matrix> eig(sym);
  const Vector& lambda = eig.eigenvalues();
  const double top = lambda.cwiseAbs().maxCoeff();
  if (lambda.minCoeff() < -1e-10 * top)
    throw InputError(name + " is not positive semi-definite (eigenvalue " +
                                std::to_string(lambda.minCoeff()) + ")");
  return eig.eigenvectors() * lambda.cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

double RegularizedGammaP(double a, double x) {
  if (!(a > 0) || !(x >= 0) || std::isnan(x)) return std::numeric_limits<double>::quiet_NaN();
  if (x == 0) return 0.0;
  if (std::isinf(x)) return 1.0;
  const double log_prefix = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1) {
    // Series: P = e^{-x} x^a / Gamma(a+1) * sum_k x^k / ((a+1)...(a+k)).
    double term = 1.0 / a, sum = term;
    for (int k = 1; k < 100000; ++k) {
      term *= x / (a + k);
      sum += term;
      if (std::fabs(term) < std::fabs(sum) * 1e-17) break;
    }
    return std::min(1.0, sum * std::exp(log_prefix));
  }
  // Continued fraction for Q = 1 - P (modified Lentz).
  const double tiny = 1e-300;
  double b = x + 1 - a, c = 1 / tiny, d = 1 / b, h = d;
  for (int k = 1; k < 100000; ++k) {
    const double an = -k * (k - a);
    b += 2;
    d = an * d + b;
    if (std::fabs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1 / d;
    const double delta = d * c;
    h *= delta;
    if (std::fabs(delta - 1) < 1e-16) break;
  }
  return std::max(0.0, 1.0 - std::exp(log_prefix) * h);
}

double ChiSquareQuantile(double p, double dof) {
  if (!(p > 0 && p < 1) || !(dof > 0)) return std::numeric_limits<double>::quiet_NaN();
  // Wilson–Hilferty start, then bisection on a bracket refined by Newton where it helps.
  const double z = NormalQuantile(p);
  const double h = 2.0 / (9.0 * dof);
  double x = dof * std::pow(std::max(1e-3, 1 - h + z * std::sqrt(h)), 3);
  double lo = 0.0, hi = std::max(2 * x, dof + 40 * std::sqrt(2 * dof) + 100);
  while (RegularizedGammaP(0.5 * dof, 0.5 * hi) < p) hi *= 2;
  x = std::min(std::max(x, lo), hi);
  for (int it = 0; it < 300; ++it) {
    const double f = RegularizedGammaP(0.5 * dof, 0.5 * x) - p;
    if (f == 0) return x;
    if (f < 0) lo = x; else hi = x;
    // Newton step with the chi-square density; fall back to bisection outside the bracket.
    const double log_pdf = (0.5 * dof - 1) * std::log(x) - 0.5 * x - 0.5 * dof * std::log(2.0) -
                           std::lgamma(0.5 * dof);
    double next = x - f / std::exp(log_pdf);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::fabs(next - x) <= 1e-15 * x) return next;
    x = next;
    if (hi - lo <= 1e-15 * hi) break;
  }
  return x;
}

double NormalQuantile(double p) {
  if (!(p > 0 && p < 1)) return std::numeric_limits<double>::quiet_NaN();
  // Bisection on Phi(x) = erfc(-x / sqrt 2) / 2: slow-ish but exact to the last bits.
  double lo = -40, hi = 40;
  for (int it = 0; it < 200 && hi - lo > 1e-15 * std::max(1.0, std::fabs(lo)); ++it) {
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

Matrix SamplePath(const LinearModel& model, const Matrix& P0, double dt, long long steps,
                  std::uint64_t seed, long long run) {
  if (steps < 0) throw InputError("steps must be >= 0");
  if (steps > (1LL << 28)) throw InputError("steps must be <= 2^28 for a path");
  MonteCarloOptions o;
  o.dt = dt;
  o.duration = static_cast<double>(steps) * dt;
  o.record_every = std::max<long long>(1, steps);
  o.first_run = run;
  const Prepared p = Prepare(model, P0, o, false);
  const Matrix S0 = PsdSquareRoot(p.P0, "P0");
  const Matrix Sd = PsdSquareRoot(p.Qd, "Qd");
  const Eigen::Index n = p.Phi.rows();
  NormalStream normal(RunSeed(seed, run));
  Vector u(n), x(n), next(n);
  normal.Fill(&u);
  x.noalias() = S0 * u;
  Matrix path(n, steps + 1);
  path.col(0) = x;
  for (long long k = 0; k < steps; ++k) {
    normal.Fill(&u);
    next.noalias() = p.Phi * x;
    next.noalias() += Sd * u;
    x.swap(next);
    path.col(k + 1) = x;
  }
  return path;
}

namespace {

MonteCarloSummary SummarizeImpl(const LinearModel& model, const Matrix& P0,
                                const std::vector<MeasurementSpec>* measurements,
                                const MonteCarloOptions& options, const MonteCarloSums& sums) {
  const Prepared p = Prepare(model, P0, options, false, measurements);
  const Eigen::Index n = p.Phi.rows();
  if (sums.steps != p.record_steps || sums.x.size() != p.record_steps.size() ||
      (!sums.x.empty() && static_cast<Eigen::Index>(sums.x[0].size()) != n))
    throw InputError("the sums do not belong to this model and these options "
                                "(recorded steps or states differ)");
  if (sums.runs < 1) throw InputError("the sums hold no runs");
  MonteCarloSummary result;
  result.status = p.status;
  result.message = p.message;
  result.warnings = p.warnings;
  result.runs = sums.runs;
  result.confidence = options.confidence;
  result.sums = sums;
  const Reference ref = Propagated(p, options.rank_tolerance, false);
  if (!ref.finite) {
    result.status = Status::kOverflow;
    result.message = "the propagated covariance became non-finite";
    return result;
  }
  const double N = static_cast<double>(sums.runs);
  const double c = options.confidence;
  const double chi_lo = ChiSquareQuantile(0.5 * (1 - c), N) / N;
  const double chi_hi = ChiSquareQuantile(0.5 * (1 + c), N) / N;
  const double z = NormalQuantile(0.5 * (1 + c));
  // chi-square(N d)/N bounds at level `level`, computed once per (rank, level).
  std::map<std::pair<int, double>, std::pair<double, double>> nees_cache;
  auto nees_bounds = [&](int rank, double level) -> const std::pair<double, double>& {
    auto it = nees_cache.find({rank, level});
    if (it == nees_cache.end()) {
      const double Nd = N * rank;
      it = nees_cache
               .emplace(std::make_pair(rank, level),
                        std::make_pair(ChiSquareQuantile(0.5 * (1 - level), Nd) / N,
                                       ChiSquareQuantile(0.5 * (1 + level), Nd) / N))
               .first;
    }
    return it->second;
  };
  for (size_t r = 0; r < p.record_steps.size(); ++r) {
    MonteCarloRecord rec;
    rec.step = p.record_steps[r];
    rec.time = static_cast<double>(rec.step) * options.dt;
    rec.propagated_variance = ref.variance[r];
    rec.ensemble_variance.resize(n);
    rec.ensemble_mean.resize(n);
    rec.variance_lower = chi_lo * ref.variance[r];
    rec.variance_upper = chi_hi * ref.variance[r];
    rec.mean_bound = z * (ref.variance[r] / N).cwiseSqrt();
    for (Eigen::Index i = 0; i < n; ++i) {
      const double s = ref.scale[r](i);
      rec.ensemble_variance(i) = sums.xx[r][static_cast<size_t>(i)].Value() * s * s / N;
      rec.ensemble_mean(i) = sums.x[r][static_cast<size_t>(i)].Value() * s / N;
      if (ref.variance[r](i) > 0) {
        ++result.variances_checked;
        if (rec.ensemble_variance(i) < rec.variance_lower(i) ||
            rec.ensemble_variance(i) > rec.variance_upper(i))
          ++result.variances_outside;
        if (std::fabs(rec.ensemble_mean(i)) > rec.mean_bound(i)) ++result.means_outside;
      }
    }
    rec.rank = ref.rank[r];
    if (rec.rank > 0) {
      rec.nees = sums.nees[r].Value() * rec.rank / N;
      const auto& [lower, upper] = nees_bounds(rec.rank, c);
      rec.nees_lower = lower;
      rec.nees_upper = upper;
      ++result.nees_checked;
      if (rec.nees < rec.nees_lower || rec.nees > rec.nees_upper) ++result.nees_outside;
    }
    result.records.push_back(std::move(rec));
  }
  // The family-wise check: each record at level 1 - (1 - c) / (records checked).
  if (result.nees_checked > 0) {
    result.nees_fraction_outside = static_cast<double>(result.nees_outside) /
                                   static_cast<double>(result.nees_checked);
    const double family = 1 - (1 - c) / static_cast<double>(result.nees_checked);
    for (MonteCarloRecord& rec : result.records) {
      if (rec.rank <= 0) continue;
      const auto& [lower, upper] = nees_bounds(rec.rank, family);
      rec.nees_family_lower = lower;
      rec.nees_family_upper = upper;
      if (rec.nees < lower || rec.nees > upper) ++result.nees_family_outside;
    }
  }
  result.consistent = result.nees_family_outside == 0;
  return result;
}

MonteCarloSummary SimulateImpl(const LinearModel& model, const Matrix& P0,
                               const std::vector<MeasurementSpec>* measurements,
                               const MonteCarloOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  Prepared p = Prepare(model, P0, options, true, measurements);
  const bool filtered = !p.events.empty();
  const Eigen::Index n = p.Phi.rows();
  MonteCarloSums total = EmptySums(p, n);
  auto finish = [&](Status status, const std::string& message) {
    MonteCarloSummary r;
    r.status = status;
    r.message = message;
    r.warnings = p.warnings;
    r.confidence = options.confidence;
    r.sums = total;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
  };
  if (p.status != Status::kSuccess) return finish(p.status, p.message);
  const Reference ref = Propagated(p, options.rank_tolerance, true);
  if (!ref.finite)
    return finish(Status::kOverflow, "the propagated covariance became non-finite");
  const Matrix S0 = PsdSquareRoot(p.P0, "P0");
  const Matrix Sd = PsdSquareRoot(p.Qd, "Qd");
  // A mismodelled R (options.measurement_noise_scale != 1): the truth's noise, not the gains.
  std::vector<Matrix> noise_root = p.R_root;
  if (options.measurement_noise_scale != 1.0)
    for (Matrix& root : noise_root) root *= std::sqrt(options.measurement_noise_scale);

  std::atomic<bool> overflow{false}, cancelled{false};
  tbb::enumerable_thread_specific<MonteCarloSums> partial([&] { return EmptySums(p, n); });
  auto body = [&](const tbb::blocked_range<long long>& range) {
    MonteCarloSums& acc = partial.local();
    Vector u(n), x(n), next(n), w, xh, v, innovation, err;
    for (long long run = range.begin(); run != range.end(); ++run) {
      if (overflow.load(std::memory_order_relaxed) || cancelled.load(std::memory_order_relaxed))
        return;
      if (options.cancel.IsCancelled()) {
        cancelled = true;
        return;
      }
      NormalStream normal(RunSeed(options.seed, options.first_run + run));
      // The measurement noise has its own stream, so the truth paths are the unaided ones.
      NormalStream noise(RunSeed(~options.seed, options.first_run + run));
      normal.Fill(&u);
      x.noalias() = S0 * u;
      if (filtered) xh.setZero(n);  // the filter starts at the mean
      size_t rec = 0, event = 0;
      for (long long k = 0; k <= p.steps; ++k) {
        if (k > 0) {
          if (((k - 1) & 4095) == 4095 && options.cancel.IsCancelled()) {
            cancelled = true;
            return;
          }
          normal.Fill(&u);
          next.noalias() = p.Phi * x;
          next.noalias() += Sd * u;
          x.swap(next);
          if (filtered) {
            next.noalias() = p.Phi * xh;
            xh.swap(next);
          }
        }
        // z = H x + v, x_hat += K (z - H x_hat): the estimation error is x - x_hat.
        for (; event < p.events.size() && p.events[event].first == k; ++event) {
          const size_t m = p.events[event].second;
          v.resize(noise_root[m].cols());
          noise.Fill(&v);
          innovation.noalias() = p.H[m] * (x - xh);
          innovation.noalias() += noise_root[m] * v;
          xh.noalias() += ref.gains[event] * innovation;
        }
        if (rec < p.record_steps.size() && k == p.record_steps[rec]) {
          if (filtered) err = x - xh;
          const Vector& e_now = filtered ? err : x;
          if (!e_now.allFinite()) {
            overflow = true;
            return;
          }
          for (Eigen::Index i = 0; i < n; ++i) {
            const double val = e_now(i) / ref.scale[rec](i);
            if (!(std::fabs(val) < 0x1.0p30)) {  // 2^30 sigma: the path has diverged
              overflow = true;
              return;
            }
            acc.x[rec][static_cast<size_t>(i)].Add(val);
            acc.xx[rec][static_cast<size_t>(i)].Add(val * val);
          }
          if (ref.rank[rec] > 0) {
            w.noalias() = ref.whitening[rec].transpose() * e_now;
            const double e = w.squaredNorm() / ref.rank[rec];
            if (!(e < 0x1.0p58)) {
              overflow = true;
              return;
            }
            acc.nees[rec].Add(e);
          }
          ++rec;
        }
      }
      acc.runs += 1;
    }
  };
  const tbb::blocked_range<long long> all(0, options.runs, 1);
  internal::WithThreads(options.num_threads, [&] { tbb::parallel_for(all, body); });
  for (const MonteCarloSums& s : partial) total.Merge(s);
  if (cancelled) return finish(Status::kCancelled, "cancelled (interrupt) after " +
                                                                 std::to_string(total.runs) +
                                                                 " of " +
                                                                 std::to_string(options.runs) +
                                                                 " runs");
  if (overflow)
    return finish(Status::kOverflow,
                  "a sample path diverged (unstable model over this duration)");
  MonteCarloSummary result = SummarizeImpl(model, P0, measurements, options, total);
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace

MonteCarloSummary Summarize(const LinearModel& model, const Matrix& P0,
                           const MonteCarloOptions& options, const MonteCarloSums& sums) {
  return SummarizeImpl(model, P0, nullptr, options, sums);
}

MonteCarloSummary Simulate(const LinearModel& model, const Matrix& P0,
                          const MonteCarloOptions& options) {
  return SimulateImpl(model, P0, nullptr, options);
}

MonteCarloSummary SimulateFilter(const LinearModel& model, const Matrix& P0,
                                 const std::vector<MeasurementSpec>& measurements,
                                 const MonteCarloOptions& options) {
  return SimulateImpl(model, P0, &measurements, options);
}

MonteCarloSummary SummarizeFilter(const LinearModel& model, const Matrix& P0,
                                  const std::vector<MeasurementSpec>& measurements,
                                  const MonteCarloOptions& options, const MonteCarloSums& sums) {
  return SummarizeImpl(model, P0, &measurements, options, sums);
}

}  // namespace covprop
