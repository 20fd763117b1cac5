/// \file
/// FilterSteadyState (covprop/analysis/filter_steady_state.hpp): the stabilizing Riccati
/// solutions of a model with measurements, and the states without a steady state when there is
/// none. docs/riccati.md#model-level-filter-steady-state.

#include "covprop/analysis/filter_steady_state.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/core/internal/symmetric.hpp"
#include "covprop/core/internal/threads.hpp"
#include "covprop/core/internal/validation.hpp"
#include "covprop/solvers/discretization.hpp"

namespace covprop {

using Eigen::Index;

namespace {

using Clock = std::chrono::steady_clock;
// Rank and boundary tolerances of the unsteady-state search, as in the solver's mode diagnosis
// (docs/riccati.md#no-stabilizing-solution).
constexpr double kRankTol = 1e-8;
constexpr double kBoundaryTol = 1e-8;
// A state belongs to a subspace when its row of an orthonormal basis is above this.
constexpr double kSupportTol = 1e-6;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// Orthonormal basis of the null space of M (columns), singular values <= tol counted as zero.
Matrix NullSpace(const Matrix& M, double tol) {
  const Index k = M.cols();
  if (M.rows() == 0) return Matrix::Identity(k, k);
  Eigen::JacobiSVD<Matrix> svd(M, Eigen::ComputeFullV);
  Index rank = 0;
  for (Index i = 0; i < svd.singularValues().size(); ++i)
    if (svd.singularValues()(i) > tol) ++rank;
  return svd.matrixV().rightCols(k - rank);
}

// The largest A-invariant subspace in ker C (the unobservable subspace of (A, C)), orthonormal.
Matrix UnobservableSubspace(const Matrix& A, const Matrix& C) {
  const Index n = A.rows();
  const double cnorm = C.norm(), anorm = A.norm();
  Matrix V = cnorm > 0.0 ? NullSpace(C, kRankTol * cnorm) : Matrix(Matrix::Identity(n, n));
  // Shrink V to {V y : A V y in span V} until it no longer changes.
  while (V.cols() > 0) {
    Matrix AV = A * V;
    Matrix M = AV - V * (V.transpose() * AV);
    const Matrix N = NullSpace(M, kRankTol * std::max(anorm, 1e-300));
    if (N.cols() == V.cols()) break;
    V = (V * N).eval();
  }
  return V;
}

// Basis (orthonormal, in the coordinates of V's space) of the generalized eigenspace of
// Vt A V for the eigenvalues `select` picks: the range of the product of (A_u - l I) over the
// others (Cayley-Hamilton: it annihilates their generalized eigenspaces).
template <typename Select>
Matrix SelectedSubspace(const Matrix& A, const Matrix& V, Select select) {
  const Index k = V.cols();
  if (k == 0) return Matrix(A.rows(), 0);
  const Matrix Au = V.transpose() * A * V;
  const Eigen::EigenSolver<Matrix> es(Au, false);
  if (es.info() != Eigen::Success) return V;  // cannot split: take it all
  Eigen::MatrixXcd prod = Eigen::MatrixXcd::Identity(k, k);
  bool any = false, all = true;
  for (Index i = 0; i < k; ++i) {
    const std::complex<double> l = es.eigenvalues()(i);
    if (select(l)) {
      any = true;
      continue;
    }
    all = false;
    Eigen::MatrixXcd shifted = Au.cast<std::complex<double>>();
    shifted.diagonal().array() -= l;
    prod = (shifted * prod).eval();
  }
  if (!any) return Matrix(A.rows(), 0);
  if (all) return V;
  const Matrix R = prod.real();  // conjugate pairs come together: real up to rounding
  Eigen::JacobiSVD<Matrix> svd(R, Eigen::ComputeFullU);
  const double top = svd.singularValues().size() ? svd.singularValues()(0) : 0.0;
  Index rank = 0;
  for (Index i = 0; i < svd.singularValues().size(); ++i)
    if (svd.singularValues()(i) > kRankTol * top) ++rank;
  return V * svd.matrixU().leftCols(rank);
}

void AddSupport(const Matrix& basis, std::set<int>* states) {
  for (Index i = 0; i < basis.rows(); ++i)
    if (basis.cols() > 0 && basis.row(i).norm() > kSupportTol) states->insert(static_cast<int>(i));
}

// States without a steady state of the filter for (A, C, Q): those in the unstable part of
// the unobservable subspace (their variance grows without bound) and in the boundary part of
// the subspace the noise does not reach (left vectors; a measured random constant without
// noise, whose variance decays like 1/t only). docs/riccati.md#model-level-filter-steady-state.
std::vector<int> UnsteadyStates(bool continuous, const Matrix& A, const Matrix& C,
                                const Matrix& Q) {
  auto unstable = [&](std::complex<double> l) {
    return continuous ? l.real() >= -kBoundaryTol * std::max(1.0, std::abs(l))
                      : std::abs(l) >= 1.0 - kBoundaryTol;
  };
  auto boundary = [&](std::complex<double> l) {
    return continuous ? std::abs(l.real()) <= kBoundaryTol * std::max(1.0, std::abs(l))
                      : std::abs(std::abs(l) - 1.0) <= kBoundaryTol;
  };
  std::set<int> states;
  AddSupport(SelectedSubspace(A, UnobservableSubspace(A, C), unstable), &states);
  const Matrix At = A.transpose();
  AddSupport(SelectedSubspace(At, UnobservableSubspace(At, Q), boundary), &states);
  return {states.begin(), states.end()};
}

Matrix Rows(const Matrix& M, const std::vector<int>& idx) {
  Matrix out(static_cast<Index>(idx.size()), M.cols());
  for (size_t i = 0; i < idx.size(); ++i) out.row(static_cast<Index>(i)) = M.row(idx[i]);
  return out;
}
Matrix Cols(const Matrix& M, const std::vector<int>& idx) {
  Matrix out(M.rows(), static_cast<Index>(idx.size()));
  for (size_t i = 0; i < idx.size(); ++i) out.col(static_cast<Index>(i)) = M.col(idx[i]);
  return out;
}

// The measurements of the kept states when the states `removed` do not act on them: F has no
// entry from a removed state into a kept one, and each measurement sees kept states only or
// removed states only, the latter uncorrelated with the others (they are then dropped). False
// otherwise.
bool Decoupled(const Matrix& F, const MeasurementSet& m, const std::vector<int>& kept,
               const std::vector<int>& removed, std::vector<int>* rows) {
  for (int j : removed)
    for (int i : kept)
      if (F(i, j) != 0.0) return false;
  std::vector<int> dropped;
  rows->clear();
  for (Index k = 0; k < m.H.rows(); ++k) {
    bool sees_kept = false, sees_removed = false;
    for (int i : kept) sees_kept = sees_kept || m.H(k, i) != 0.0;
    for (int j : removed) sees_removed = sees_removed || m.H(k, j) != 0.0;
    if (sees_kept && sees_removed) return false;
    (sees_kept ? rows : &dropped)->push_back(static_cast<int>(k));
  }
  for (int a : *rows)
    for (int b : dropped)
      if (m.R(a, b) != 0.0) return false;
  return true;
}

// "no steady state: 1 of 2 states have none: b (the rest was solved)", at most 12 names.
std::string UnsteadyMessage(const std::vector<std::string>& names, const std::vector<int>& idx,
                            bool rest_solved) {
  std::string list;
  const size_t shown = std::min<size_t>(idx.size(), 12);
  for (size_t k = 0; k < shown; ++k) list += (k ? ", " : "") + names[static_cast<size_t>(idx[k])];
  if (idx.size() > shown) list += " and " + std::to_string(idx.size() - shown) + " more";
  return "no steady state: " + std::to_string(idx.size()) + " of " +
         std::to_string(names.size()) + " states have none: " + list +
         (rest_solved ? " (the rest was solved)" : "");
}

// The model's equation restricted to `states`: A, Q of the continuous model or of its
// discretization at dt (discrete model: F, G Qc G^T as they are).
struct Equation {
  Matrix A, Q;
  std::vector<std::string> warnings;
  Status status = Status::kSuccess;
  std::string message;
};

Equation MakeEquation(const LinearModel& model, bool model_discrete, bool continuous_filter,
                      double dt, const std::vector<int>& states) {
  Equation eq;
  const Matrix F = Cols(Rows(model.F, states), states);
  const Matrix G = Rows(model.G, states);
  if (continuous_filter || model_discrete) {
    eq.A = F;
    eq.Q = G * model.Qc * G.transpose();
    Symmetrize(&eq.Q);
    return eq;
  }
  DiscretizationSummary d = Discretize(F, G, model.Qc, dt);
  eq.warnings = d.warnings;
  eq.status = d.status;
  eq.message = d.message;
  eq.A = std::move(d.Phi);
  eq.Q = std::move(d.Qd);
  return eq;
}

// One Riccati solve over `states` into *out; the continuous filter uses the spectral density
// R dt.
void SolveOn(const LinearModel& model, bool model_discrete, bool continuous_filter, double dt,
             const MeasurementSet& m, const RiccatiOptions& ropt, const std::vector<int>& states,
             const std::vector<int>& rows, FilterSteadyStateResult* out,
             Equation* eq_out = nullptr) {
  Equation eq = MakeEquation(model, model_discrete, continuous_filter, dt, states);
  out->riccati = RiccatiSummary{};
  out->riccati.warnings = eq.warnings;
  if (eq.status != Status::kSuccess) {
    out->status = eq.status;
    out->message = "discretization failed: " + eq.message;
    return;
  }
  const EquationKind kind = continuous_filter ? EquationKind::kContinuous : EquationKind::kDiscrete;
  const Matrix H = Cols(Rows(m.H, rows), states);
  const Matrix Rk = Cols(Rows(m.R, rows), rows);
  const Matrix R = continuous_filter ? Matrix(Rk * dt) : Rk;
  Matrix P;
  RiccatiSummary s = SolveRiccati(kind, eq.A, H, eq.Q, R, &P, ropt);
  s.warnings.insert(s.warnings.begin(), eq.warnings.begin(), eq.warnings.end());
  out->riccati = s;
  out->status = s.status;
  out->message = s.message;
  out->steady_states = states;
  if (s.status == Status::kSuccess) {
    out->P_prior = P;
    out->P_posterior = continuous_filter ? P : FilteredCovariance(H, R, P);
    out->K = RiccatiGain(kind, eq.A, H, R, P);
    out->sigma_prior = out->P_prior.diagonal().cwiseMax(0.0).cwiseSqrt();
    out->sigma_posterior = out->P_posterior.diagonal().cwiseMax(0.0).cwiseSqrt();
  }
  if (eq_out) *eq_out = std::move(eq);
}

FilterSteadyStateResult SolveFilter(const LinearModel& model, bool model_discrete,
                                    bool continuous_filter, double dt, const MeasurementSet& m,
                                    const RiccatiOptions& ropt,
                                    const std::vector<std::string>& names) {
  FilterSteadyStateResult r;
  r.solved = true;
  const Index n = model.num_states();
  std::vector<int> all(static_cast<size_t>(n));
  for (Index i = 0; i < n; ++i) all[static_cast<size_t>(i)] = static_cast<int>(i);
  std::vector<int> all_rows;
  for (Index k = 0; k < m.H.rows(); ++k) all_rows.push_back(static_cast<int>(k));
  Equation eq;
  SolveOn(model, model_discrete, continuous_filter, dt, m, ropt, all, all_rows, &r, &eq);
  if (r.status != Status::kNoUniqueSolution || eq.A.size() == 0) return r;
  const std::vector<int> unsteady = UnsteadyStates(continuous_filter, eq.A, m.H, eq.Q);
  if (unsteady.empty()) return r;  // the solver's message names the modes
  r.steady_states.clear();
  std::vector<int> kept;
  for (int i : all)
    if (!std::binary_search(unsteady.begin(), unsteady.end(), i)) kept.push_back(i);
  bool rest_solved = false;
  std::vector<int> rows;
  if (!kept.empty() && Decoupled(model.F, m, kept, unsteady, &rows)) {
    // The rest evolves and is measured without the unsteady states: its filter is the
    // marginal of the full one.
    FilterSteadyStateResult part;
    SolveOn(model, model_discrete, continuous_filter, dt, m, ropt, kept, rows, &part);
    if (part.status == Status::kSuccess) {
      part.solved = true;
      r = std::move(part);
      rest_solved = true;
    }
  }
  if (!rest_solved) {
    r.P_prior = r.P_posterior = r.K = Matrix();
    r.sigma_prior = r.sigma_posterior = Vector();
  }
  r.unsteady_states = unsteady;
  r.status = Status::kNoUniqueSolution;
  r.message = UnsteadyMessage(names, unsteady, rest_solved);
  return r;
}

void ValidateMeasurements(const MeasurementSet& m, Index n) {
  const Index p = m.H.rows();
  if (m.H.cols() != n)
    throw InputError("measurements: H must be " + std::to_string(p) + " x " + std::to_string(n) +
                     " (it is " + SizeText(m.H) + ")");
  if (m.R.rows() != p || m.R.cols() != p)
    throw InputError("measurements: R must be " + std::to_string(p) + " x " + std::to_string(p) +
                     " (it is " + SizeText(m.R) + ")");
  if (!m.names.empty() && static_cast<Index>(m.names.size()) != p)
    throw InputError("measurements: " + std::to_string(m.names.size()) + " names for " +
                     std::to_string(p) + " rows of H");
  RequireFinite(m.H, "measurements: H");
  RequireFinite(m.R, "measurements: R");
  if (!IsExactlySymmetric(m.R)) throw InputError("measurements: R must be symmetric");
  if (p > 0) {
    const Eigen::SelfAdjointEigenSolver<Matrix> es(m.R, Eigen::EigenvaluesOnly);
    const double big = es.eigenvalues().cwiseAbs().maxCoeff();
    if (!(es.eigenvalues().minCoeff() > 64.0 * static_cast<double>(p) * 2.2e-16 * big))
      throw InputError("measurements: R must be symmetric positive definite (smallest eigenvalue " +
                       Num(es.eigenvalues().minCoeff()) + ")");
  }
}

std::string ResultText(const char* what, const FilterSteadyStateResult& r) {
  std::string s = std::string(what) + " " + ToString(r.status);
  if (r.riccati.n > 0 && std::isfinite(r.riccati.relative_residual))
    s += " (residual " + Num(r.riccati.relative_residual) + ", " +
         std::to_string(r.riccati.iterations) + " iterations)";
  return s;
}

}  // namespace

MeasurementSet MakeMeasurementSet(const LinearModel& model,
                                  const std::vector<FilterMeasurement>& measurements) {
  const Index n = model.num_states(), p = static_cast<Index>(measurements.size());
  MeasurementSet m;
  m.H = Matrix::Zero(p, n);
  m.R = Matrix::Zero(p, p);
  std::set<std::string> seen;
  for (Index k = 0; k < p; ++k) {
    const FilterMeasurement& z = measurements[static_cast<size_t>(k)];
    if (z.name.empty()) throw InputError("measurement " + std::to_string(k + 1) + ": empty name");
    if (!seen.insert(z.name).second)
      throw InputError("measurement '" + z.name + "': duplicate name");
    if (!(std::isfinite(z.sigma) && z.sigma > 0.0))
      throw InputError("measurement '" + z.name + "': sigma must be finite and > 0");
    for (const auto& [state, c] : z.states) {
      if (!std::isfinite(c))
        throw InputError("measurement '" + z.name + "': coefficient of '" + state +
                         "' is not finite");
      const auto i = model.states.Find(state);
      if (!i) throw InputError("measurement '" + z.name + "': no state named '" + state + "'");
      m.H(k, *i) += c;
    }
    m.R(k, k) = z.sigma * z.sigma;
    m.names.push_back(z.name);
  }
  return m;
}

bool FilterSteadyStateOptions::IsValid(std::string* error) const {
  std::string why;
  if (!(std::isfinite(dt) && dt >= 0.0)) why = "dt must be finite and >= 0";
  else if (!continuous && !discrete) why = "continuous, discrete: at least one must be true";
  else if (std::string r; !riccati.IsValid(&r)) why = "riccati." + r;
  else if (std::string t; !internal::ValidThreadCount(num_threads, &t)) why = t;
  if (why.empty()) return true;
  if (error) *error = why;
  return false;
}

std::string FilterSteadyStateSummary::BriefReport() const {
  std::string s = "filter steady state, n = " + std::to_string(state_names.size()) +
                  ", p = " + std::to_string(measurement_names.size());
  if (dt > 0.0) s += ", dt = " + Num(dt) + " s";
  s += std::string(": ") + ToString(status);
  if (!message.empty()) s += " (" + message + ")";
  if (continuous.solved) s += "; " + ResultText("continuous", continuous);
  if (discrete.solved) s += "; " + ResultText("discrete", discrete);
  s += ", " + Num(seconds) + " s";
  if (!warnings.empty()) s += ", " + std::to_string(warnings.size()) + " warning(s)";
  return s;
}

FilterSteadyStateSummary FilterSteadyState(const LinearModel& model, EquationKind kind,
                                           const MeasurementSet& m,
                                           const FilterSteadyStateOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("FilterSteadyStateOptions: " + why);
  model.Validate();
  const Index n = model.num_states();
  ValidateMeasurements(m, n);
  const bool model_discrete = kind == EquationKind::kDiscrete;
  if (!model_discrete && !(options.dt > 0.0))
    throw InputError("FilterSteadyStateOptions: dt must be > 0 for a continuous model (the "
                     "measurement sample interval)");
  const auto start = Clock::now();
  FilterSteadyStateSummary s;
  s.dt = model_discrete ? 0.0 : options.dt;
  s.state_names = model.states.size() == n ? model.states.names() : std::vector<std::string>{};
  if (s.state_names.empty())
    for (Index i = 0; i < n; ++i)
      s.state_names.push_back(std::string("x").append(std::to_string(i + 1)));
  s.measurement_names = m.names;
  if (s.measurement_names.empty())
    for (Index k = 0; k < m.H.rows(); ++k)
      s.measurement_names.push_back(std::string("z").append(std::to_string(k + 1)));
  RiccatiOptions ropt = options.riccati;
  ropt.num_threads = options.num_threads;
  if (n == 0) return s;
  if (model_discrete && !options.discrete) {
    s.status = Status::kNotApplicable;
    s.message = "a discrete model has no continuous filter";
    return s;
  }
  if (options.continuous && !model_discrete)
    s.continuous = SolveFilter(model, false, true, s.dt, m, ropt, s.state_names);
  if (options.discrete)
    s.discrete = SolveFilter(model, model_discrete, false, s.dt, m, ropt, s.state_names);
  for (const auto* r : {&s.continuous, &s.discrete}) {
    if (!r->solved) continue;
    const char* what = r == &s.continuous ? "continuous: " : "discrete: ";
    for (const std::string& w : r->riccati.warnings) s.warnings.push_back(what + w);
    if (s.status == Status::kSuccess && r->status != Status::kSuccess) {
      s.status = r->status;
      s.message = what + r->message;
    }
  }
  s.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return s;
}

FilterSteadyStateSummary FilterSteadyState(const LoadedModel& model, const MeasurementSet& m,
                                           const FilterSteadyStateOptions& options) {
  FilterSteadyStateOptions o = options;
  if (o.dt == 0.0 && model.default_dt) o.dt = *model.default_dt;
  return FilterSteadyState(model.model,
                           model.discrete ? EquationKind::kDiscrete : EquationKind::kContinuous,
                           m, o);
}

}  // namespace covprop
