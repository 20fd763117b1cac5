/// \file
/// Design versus truth (CovarianceAnalysisOptions::design): the design filter's gains on the
/// truth model, the augmented recursion over [truth state; estimation error]
/// (docs/analysis.md#design-versus-truth).

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "covariance_analysis_loop.hpp"
#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/internal/symmetric.hpp"
#include "covprop/solvers/discretization.hpp"

namespace covprop::analysis_internal {
namespace {

using Clock = std::chrono::steady_clock;

Vector Sigma(const Matrix& P) { return P.diagonal().cwiseMax(0.0).cwiseSqrt(); }

// Phi and Qd of one model over dt; false (status set) when the discretization fails.
bool Discretized(const LinearModel& m, bool discrete, double dt, Matrix* phi, Matrix* qd,
                 CovarianceAnalysisSummary* s) {
  if (discrete) {
    *phi = m.F;
    *qd = m.G * m.Qc * m.G.transpose();
    Symmetrize(qd);
    return true;
  }
  DiscretizationOptions dopt;
  dopt.method = DiscretizationOptions::Method::kAuto;
  const DiscretizationSummary d = Discretize(m, dt, dopt);
  if (d.status != Status::kSuccess) {
    s->status = d.status;
    s->message = "discretization failed: " + d.message;
    return false;
  }
  s->discretize_seconds += d.seconds;
  ++s->discretizations;
  for (const auto& w : d.warnings)
    if (std::find(s->warnings.begin(), s->warnings.end(), w) == s->warnings.end())
      s->warnings.push_back(w);
  *phi = d.Phi;
  *qd = d.Qd;
  return true;
}

// The truth's H and R of each design measurement (same name, same number of rows).
struct TruthRows {
  Matrix H, R;
};

}  // namespace

CovarianceAnalysisSummary RunDesign(Input& truth, const LoadedModel& design,
                                    const CovarianceAnalysisOptions& o) {
  CovarianceAnalysisSummary s;
  const LinearModel& Lt = truth.model;
  const LinearModel& Ld = design.model;
  const Index nt = Lt.num_states(), nd = Ld.num_states();
  if (nt == 0)
    throw InputError(truth.source.empty() ? std::string("the model has no states")
                                          : truth.source + ": the model has no states");
  if (nd == 0) Fail("design: the design model has no states");
  if (design.discrete != truth.discrete)
    Fail("design: the design and the truth model must both be continuous or both discrete");
  Resolve(truth, o, &s);
  if (design.discrete && design.default_dt &&
      std::abs(s.dt - *design.default_dt) > 1e-12 * s.dt)
    Fail("design: dt " + Fmt(s.dt) + " differs from the design model's step (dt: " +
         Fmt(*design.default_dt) + ")");
  s.method = truth.discrete ? CovarianceAnalysisMethod::kDiscreteModel
                            : CovarianceAnalysisMethod::kVanLoanBlockPredict;
  s.budget_stride = 0;
  if (o.error_budget && !truth.discrete)
    s.warnings.push_back("error budget: not computed with a design model");

  // Design states by name in the truth: the selection M (nd x nt), e = x_hat - M x.
  Matrix M = Matrix::Zero(nd, nt);
  for (Index i = 0; i < nd; ++i) {
    const std::string& name = Ld.states.names()[static_cast<size_t>(i)];
    const auto t = Lt.states.Find(name);
    if (!t) Fail("design: state '" + name + "' is not a state of the truth model");
    s.truth_states.push_back(*t);
    M(i, *t) = 1.0;
    s.state_names.push_back(name);
    s.state_units.push_back(static_cast<size_t>(i) < design.state_units.size()
                                ? design.state_units[static_cast<size_t>(i)]
                                : std::string());
  }
  for (const auto& b : design.blocks)
    if (b.type == "ins")
      for (Index i = 0; i < b.size; ++i) s.navigation_states.push_back(b.offset + i);
  if (s.navigation_states.empty())
    for (Index i = 0; i < nd; ++i) s.navigation_states.push_back(i);

  // The filter's measurements and schedule are the design's; the truth's H and R act on x.
  Input din;
  din.model = Ld;
  din.measurements = &design.measurements;
  std::vector<Epochs> epochs = ScheduleUpdates(din, o, s);
  std::vector<TruthRows> truth_rows;
  for (const Epochs& e : epochs) {
    const MeasurementSpec* match = nullptr;
    if (truth.measurements)
      for (const MeasurementSpec& m : *truth.measurements)
        if (m.name == e.spec->name) match = &m;
    if (!match)
      Fail("design: measurement '" + e.spec->name + "' is not a measurement of the truth model");
    if (match->size() != e.spec->size())
      Fail("design: measurement '" + e.spec->name + "' has " + std::to_string(e.spec->size()) +
           " rows but " + std::to_string(match->size()) + " in the truth model");
    truth_rows.push_back({match->DenseH(nt), match->R});
    s.updates.push_back({e.spec->name, 0, 0});
  }
  s.consider_states = ConsiderStates(Ld, o);
  const std::vector<Matrix> Hd = [&] {
    std::vector<Matrix> out;
    for (const Epochs& e : epochs) out.push_back(e.spec->DenseH(nd));
    return out;
  }();

  Matrix phi_t, qd_t, phi_d, qd_d;
  if (!Discretized(Lt, truth.discrete, s.dt, &phi_t, &qd_t, &s) ||
      !Discretized(Ld, design.discrete, s.dt, &phi_d, &qd_d, &s))
    return s;
  if (truth.discrete) s.discretizations = 2;
  // y = [x; e]: x+ = Phi_t x + w, e+ = Phi_d e + (Phi_d M - M Phi_t) x - M w.
  const Index na = nt + nd;
  Matrix A = Matrix::Zero(na, na), B(na, nt);
  A.topLeftCorner(nt, nt) = phi_t;
  A.bottomLeftCorner(nd, nt) = phi_d * M - M * phi_t;
  A.bottomRightCorner(nd, nd) = phi_d;
  B.topRows(nt) = Matrix::Identity(nt, nt);
  B.bottomRows(nd) = -M;
  Matrix Qa = B * qd_t * B.transpose();
  Symmetrize(&Qa);
  // x_hat(0) = 0 (the mean), so e(0) = -M x(0).
  Matrix Pa = B * *truth.P0 * B.transpose();
  Symmetrize(&Pa);
  Matrix& Pd = s.believed_P;
  Pd = design.P0;
  Matrix tmp;
  auto record = [&](double t, CovarianceRecordKind kind) {
    s.records.push_back({t, Sigma(Pa.bottomRightCorner(nd, nd)), kind});
    s.believed_records.push_back({t, Sigma(Pd), kind});
  };
  auto finish = [&](long long done) {
    s.steps_done = done;
    s.P = Pa.bottomRightCorner(nd, nd);
  };

  // The updates due at step k: the design's gain K = Pd Hd^T (Hd Pd Hd^T + Rd)^{-1}, its own
  // Joseph update, and for the truth [x; e] <- [[I, 0], [K (Ht - Hd M), I - K Hd]] [x; e] + K v.
  auto update = [&](long long k, bool rec) -> bool {
    const double t = s.dt * static_cast<double>(k);
    bool updated = false;
    for (size_t i = 0; i < epochs.size(); ++i) {
      Epochs& e = epochs[i];
      if (!e.Due(k)) continue;
      const MeasurementSpec& m = *e.spec;
      const double tj = e.Take();
      if (m.schedule.InOutage(tj)) {
        ++s.updates[i].skipped;
        continue;
      }
      if (!updated && rec) record(t, CovarianceRecordKind::kPredicted);
      updated = true;
      Matrix S = Hd[i] * Pd * Hd[i].transpose() + m.R;
      Symmetrize(&S);
      const Eigen::LLT<Matrix> llt(S);
      if (llt.info() != Eigen::Success) {
        s.status = Status::kNotPositiveDefinite;
        s.message = "measurement '" + m.name + "' at t = " + Fmt(t) +
                    " s: the design's innovation covariance is not positive definite";
        return false;
      }
      Matrix K = llt.solve(Hd[i] * Pd).transpose();  // Pd symmetric: (S^{-1} Hd Pd)^T
      for (const Index c : s.consider_states) K.row(c).setZero();
      const Matrix Ad = Matrix::Identity(nd, nd) - K * Hd[i];
      tmp.noalias() = Ad * Pd;
      Pd.noalias() = tmp * Ad.transpose();
      Pd.noalias() += K * m.R * K.transpose();
      Symmetrize(&Pd);
      Matrix U = Matrix::Identity(na, na);
      U.bottomLeftCorner(nd, nt) = K * (truth_rows[i].H - Hd[i] * M);
      U.bottomRightCorner(nd, nd) = Ad;
      tmp.noalias() = U * Pa;
      Pa.noalias() = tmp * U.transpose();
      Pa.bottomRightCorner(nd, nd).noalias() += K * truth_rows[i].R * K.transpose();
      Symmetrize(&Pa);
      ++s.updates[i].updates;
    }
    if (rec)
      record(t, updated ? CovarianceRecordKind::kUpdated : CovarianceRecordKind::kPropagated);
    return true;
  };

  const auto start = Clock::now();
  auto stop = [&](long long done) {
    finish(done);
    s.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  };
  if (!update(0, true)) {
    stop(0);
    return s;
  }
  const long long steps = s.steps;
  for (long long k = 1; k <= steps; ++k) {
    if (k == 1 || (k & 1023) == 0) {
      if (CancellationRequested() || (o.cancel_requested && o.cancel_requested())) {
        s.status = Status::kCancelled;
        s.message = "cancelled after " + std::to_string(k - 1) + " of " + std::to_string(steps) +
                    " steps";
        stop(k - 1);
        return s;
      }
      if (k > 1 && o.progress) o.progress(static_cast<double>(k - 1) / static_cast<double>(steps));
    }
    tmp.noalias() = A * Pa;
    Pa.noalias() = tmp * A.transpose();
    Pa += Qa;
    Symmetrize(&Pa);
    tmp.noalias() = phi_d * Pd;
    Pd.noalias() = tmp * phi_d.transpose();
    Pd += qd_d;
    Symmetrize(&Pd);
    if (!Pa.allFinite() || !Pd.allFinite()) {
      s.status = Status::kOverflow;
      s.message = "the covariance overflowed at t = " + Fmt(s.dt * static_cast<double>(k)) + " s";
      stop(k - 1);
      return s;
    }
    if (!update(k, k % s.record_stride == 0 || k == steps)) {
      stop(k);
      return s;
    }
  }
  stop(steps);
  if (o.progress) o.progress(1.0);
  return s;
}

}  // namespace covprop::analysis_internal
