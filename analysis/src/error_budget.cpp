#include "covprop/analysis/error_budget.hpp"
#include "covprop/core/error.hpp"

#include <cmath>
#include <map>
#include <stdexcept>

#include "covprop/core/internal/symmetric.hpp"
#include "covprop/core/internal/validation.hpp"

namespace covprop {
namespace {

using Index = Eigen::Index;

std::string NoiseGroupName(const LinearModel& model, Index k) {
  if (static_cast<size_t>(k) >= model.noise_names.size() || model.noise_names[k].empty())
    return "noise" + std::to_string(k);
  const std::string& name = model.noise_names[k];
  const size_t dot = name.rfind('.');
  return dot == std::string::npos || dot == 0 ? name : name.substr(0, dot);
}

}  // namespace

std::vector<BudgetSource> DefaultBudgetSources(const LinearModel& model, const Matrix& P0) {
  std::vector<BudgetSource> out;
  const Index n = model.num_states();
  if (P0.rows() != n || P0.cols() != n)
    throw InputError("P0 is " + SizeText(P0) + " but the model has " +
                                std::to_string(n) + " states");
  if (model.states.size() == n && model.states.num_blocks() > 0) {
    for (const StateBlock& b : model.states.blocks()) {
      if (b.size() == 0) continue;
      if (P0.block(b.offset, b.offset, b.size(), b.size()).cwiseAbs().maxCoeff() == 0.0) continue;
      BudgetSource s;
      s.kind = BudgetSource::Kind::kInitial;
      s.name = "P0:" + b.name;
      for (Index i = 0; i < b.size(); ++i) s.indices.push_back(b.offset + i);
      out.push_back(std::move(s));
    }
  } else if (P0.cwiseAbs().maxCoeff() > 0) {
    BudgetSource s;
    s.kind = BudgetSource::Kind::kInitial;
    s.name = "P0";
    for (Index i = 0; i < n; ++i) s.indices.push_back(i);
    out.push_back(std::move(s));
  }
  std::map<std::string, size_t> group;
  for (Index k = 0; k < model.num_noises(); ++k) {
    if (model.Qc(k, k) == 0.0 || model.G.col(k).cwiseAbs().maxCoeff() == 0.0) continue;
    const std::string name = "noise:" + NoiseGroupName(model, k);
    auto it = group.find(name);
    if (it == group.end()) {
      group[name] = out.size();
      BudgetSource s;
      s.kind = BudgetSource::Kind::kNoise;
      s.name = name;
      out.push_back(std::move(s));
      it = group.find(name);
    }
    out[it->second].indices.push_back(k);
  }
  return out;
}

ErrorBudget::ErrorBudget(const LinearModel& model, const Matrix& P0,
                         std::vector<BudgetSource> sources)
    : model_(&model), sources_(std::move(sources)) {
  const Index n = model.num_states(), m = model.num_noises();
  if (P0.rows() != n || P0.cols() != n)
    throw InputError("P0 is " + SizeText(P0) + " but the model has " +
                                std::to_string(n) + " states");
  if (model.G.rows() != n || model.Qc.rows() != m || model.Qc.cols() != m)
    throw InputError("the model's G, Qc do not fit its F");
  RequireFinite(P0, "P0");
  std::vector<char> state_used(n, 0), noise_used(m, 0);
  Matrix p_rest = P0;
  for (const BudgetSource& s : sources_) {
    if (s.kind == BudgetSource::Kind::kInitialCorrelation ||
        s.kind == BudgetSource::Kind::kNoiseCorrelation)
      throw InputError("source '" + s.name + "': correlation parts are added "
                                  "automatically, do not list them");
    if (s.indices.empty()) throw InputError("source '" + s.name + "' is empty");
    if (s.kind == BudgetSource::Kind::kMeasurement) {  // zero until the caller's updates
      if (s.indices.size() != 1 || s.indices[0] < 0)
        throw InputError("source '" + s.name + "': a measurement source has one index >= 0");
      parts_.push_back(Matrix::Zero(n, n));
      continue;
    }
    const bool initial = s.kind == BudgetSource::Kind::kInitial;
    const Index limit = initial ? n : m;
    auto& used = initial ? state_used : noise_used;
    for (Index i : s.indices) {
      if (i < 0 || i >= limit)
        throw InputError("source '" + s.name + "': index " + std::to_string(i) +
                                    " out of range");
      if (used[i])
        throw InputError("source '" + s.name + "': index " + std::to_string(i) +
                                    " is in two sources");
      used[i] = 1;
    }
    if (initial) {
      Matrix part = Matrix::Zero(n, n);
      part(s.indices, s.indices) = P0(s.indices, s.indices);
      p_rest(s.indices, s.indices).setZero();
      parts_.push_back(part);
    } else {
      parts_.push_back(Matrix::Zero(n, n));
    }
  }
  // The remainders: P0's correlations between blocks (and blocks not listed), W's correlations
  // between groups (and noises not listed). Kept so the parts always sum to the total.
  const double p_scale = P0.cwiseAbs().maxCoeff();
  if (p_rest.cwiseAbs().maxCoeff() > 1e-15 * p_scale) {
    BudgetSource s;
    s.kind = BudgetSource::Kind::kInitialCorrelation;
    s.name = "P0:other";
    sources_.push_back(s);
    parts_.push_back(p_rest);
  }
  ComputeNoiseParts(model.G);
  Matrix w_rest_check = model.G * model.Qc * model.G.transpose();
  for (const Matrix& w : w_parts_)
    if (w.size()) w_rest_check -= w;
  const double w_scale = (model.G * model.Qc * model.G.transpose()).cwiseAbs().maxCoeff();
  if (w_rest_check.cwiseAbs().maxCoeff() > 1e-15 * w_scale) {
    BudgetSource s;
    s.kind = BudgetSource::Kind::kNoiseCorrelation;
    s.name = "noise:other";
    sources_.push_back(s);
    parts_.push_back(Matrix::Zero(n, n));
    ComputeNoiseParts(model.G);
  }
  options_.method = DiscretizationOptions::Method::kAuto;
  tmp_.resize(n, n);
}

void ErrorBudget::ComputeNoiseParts(const Matrix& G) {
  const Matrix& Qc = model_->Qc;
  w_parts_.assign(sources_.size(), Matrix());
  Matrix w_rest = G * Qc * G.transpose();
  Symmetrize(&w_rest);
  for (size_t k = 0; k < sources_.size(); ++k) {
    const BudgetSource& s = sources_[k];
    if (s.kind != BudgetSource::Kind::kNoise) continue;
    const Matrix g = G(Eigen::all, s.indices);
    Matrix w = g * Qc(s.indices, s.indices) * g.transpose();
    Symmetrize(&w);
    w_rest -= w;
    w_parts_[k] = std::move(w);
  }
  for (size_t k = 0; k < sources_.size(); ++k)
    if (sources_[k].kind == BudgetSource::Kind::kNoiseCorrelation) w_parts_[k] = w_rest;
  cached_G_ = G;
  cached_dt_ = 0.0;  // invalidate the discretization cache
}

bool ErrorBudget::Advance(const Matrix& F, double dt) {
  const Index n = model_->num_states();
  if (model_->G.rows() != cached_G_.rows() || model_->G.cols() != cached_G_.cols())
    throw InputError("ErrorBudget::Advance: the model's G changed size");
  if (model_->G != cached_G_) ComputeNoiseParts(model_->G);
  if (F.rows() != n || F.cols() != n)
    throw InputError("F is " + SizeText(F) + " but the budget has " +
                                std::to_string(n) + " states");
  if (!(dt == cached_dt_ && F == cached_F_)) {
    const Matrix zero_w = Matrix::Zero(n, n);
    const DiscretizationSummary base = Discretize(F, zero_w, dt, options_);  // Phi alone
    if (base.status != Status::kSuccess) return false;
    std::vector<Matrix> qd(parts_.size());
    for (size_t s = 0; s < parts_.size(); ++s) {
      if (w_parts_[s].size() == 0) continue;
      const DiscretizationSummary d = Discretize(F, w_parts_[s], dt, options_);
      if (d.status != Status::kSuccess) return false;
      qd[s] = d.Qd;
    }
    phi_ = base.Phi;
    qd_ = std::move(qd);
    cached_F_ = F;
    cached_dt_ = dt;
  }
  Advance(phi_, qd_);
  time_ += dt;
  return true;
}

void ErrorBudget::Advance(const Matrix& Phi, const std::vector<Matrix>& qd_parts) {
  const Index n = model_->num_states();
  if (Phi.rows() != n || Phi.cols() != n || qd_parts.size() != parts_.size())
    throw InputError("ErrorBudget::Advance: Phi or the Qd list does not fit");
  for (size_t s = 0; s < parts_.size(); ++s) {
    tmp_.noalias() = Phi * parts_[s];
    parts_[s].noalias() = tmp_ * Phi.transpose();
    if (qd_parts[s].size()) parts_[s] += qd_parts[s];
    Symmetrize(&parts_[s]);
  }
}

Matrix ErrorBudget::Total() const {
  const Index n = model_->num_states();
  Matrix total = Matrix::Zero(n, n);
  for (const Matrix& p : parts_) total += p;
  return total;
}

Matrix ErrorBudget::Variances() const {
  const Index n = model_->num_states();
  Matrix v(n, static_cast<Index>(parts_.size()));
  for (size_t s = 0; s < parts_.size(); ++s) v.col(static_cast<Index>(s)) = parts_[s].diagonal();
  return v;
}

}  // namespace covprop
