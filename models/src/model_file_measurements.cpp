/// \file
/// The `measurements:` section of a model file (docs/model-files.md#measurements): each entry
/// turned into a MeasurementSpec (covprop/models/measurements.hpp) with sparse rows of H, R
/// and its schedule. Every problem is a one-line `FILE:LINE: key 'x': problem`.

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>

#include "covprop/models/measurements.hpp"
#include "model_file_assembler.hpp"

namespace covprop::model_file_internal {
namespace {

// The INS-block kinds: which navigation states (local names) they measure, with which sign,
// and whether the rows split into horizontal and vertical sigmas.
struct InsKind {
  const char* name;
  std::array<const char*, 3> states;
  int rows;
  double sign;
  bool horizontal_vertical;
};
constexpr InsKind kInsKinds[] = {
    {"position_fix", {"r.N", "r.E", "r.D"}, 3, 1.0, true},
    {"velocity_fix", {"v.N", "v.E", "v.D"}, 3, 1.0, true},
    {"zupt", {"v.N", "v.E", "v.D"}, 3, 1.0, false},
    // Height is up: h = -D, so an error in height is -r.D.
    {"height", {"r.D", "", ""}, 1, -1.0, false},
    // psi is true minus computed attitude (psi' = -C_b^n eps, docs/imu-ins-models.md), so the
    // computed yaw's error of a level vehicle is -psi.D.
    {"heading", {"psi.D", "", ""}, 1, -1.0, false},
};

const InsKind* FindInsKind(const std::string& kind) {
  for (const InsKind& k : kInsKinds)
    if (kind == k.name) return &k;
  return nullptr;
}

std::string KindList() {
  std::string s;
  for (const std::string& k : MeasurementKinds()) s += (s.empty() ? "" : ", ") + k;
  return s;
}

MeasurementRow SparseRow(MapReader& r, const std::string& key, const Vector& h) {
  MeasurementRow row;
  for (Eigen::Index i = 0; i < h.size(); ++i)
    if (h(i) != 0.0) {
      row.columns.push_back(i);
      row.coefficients.push_back(h(i));
    }
  if (row.columns.empty()) r.Fail(key, "the measurement measures nothing (every coefficient is 0)");
  return row;
}

}  // namespace

// One linear-combination row from `states:` and `add:` of mapping rr; *white gets the added
// outputs' white-noise variance (eq. 4.87, as for outputs).
MeasurementRow Assembler::MeasurementRowOf(MapReader& rr, double* white) {
  const Eigen::Index n = out_.model.F.rows();
  Vector h = Vector::Zero(n);
  if (!rr.Has("states") && !rr.Has("add"))
    rr.Fail("states", "missing (a measurement needs states, add, rows or a kind)");
  if (rr.Has("states")) {
    MapReader terms(file_, rr.Get("states"), rr.Key("states"));
    for (const std::string& state : terms.KeyNames()) {
      const auto i = out_.model.states.Find(state);
      if (!i) terms.Fail(state, "no state named '" + state + "'");
      h(*i) += terms.Number(state);
    }
  }
  if (rr.Has("add"))
    for (const std::string& o : rr.Strings("add")) {
      const Eigen::Index row = OutputRow(rr, "add", o);
      h += out_.model.H.row(row).transpose();
      *white += out_.model.R(row, row);
    }
  return SparseRow(rr, rr.Has("states") ? "states" : "add", h);
}

void Assembler::Measurement(MapReader& r) {
  MeasurementSpec m;
  m.line = r.line();
  m.name = r.String("name");
  if (!ValidName(m.name)) r.Fail("name", "'" + m.name + "' is not a valid name");
  for (const MeasurementSpec& e : out_.measurements)
    if (e.name == m.name) r.Fail("name", "measurement '" + m.name + "' is named twice");
  m.kind = r.String("kind", "states");
  const InsKind* ins = FindInsKind(m.kind);
  if (m.kind != "states" && !ins)
    r.Fail("kind", "unknown measurement kind '" + m.kind + "' (known: " + KindList() + ")");

  std::vector<double> white;  // per row: variance from added outputs
  if (ins) {
    std::string block;
    if (r.Has("block")) {
      block = r.String("block");
      const auto it = std::find_if(placed_.begin(), placed_.end(),
                                   [&](const Placed& p) { return p.name == block; });
      if (it == placed_.end()) r.Fail("block", "no block named '" + block + "'");
      if (it->type != "ins")
        r.Fail("block", "block '" + block + "' is of type " + it->type + ", needs ins");
    } else {
      for (const Placed& p : placed_)
        if (p.type == "ins") {
          if (!block.empty())
            r.Fail("kind", "the model has several ins blocks: name one with block:");
          block = p.name;
        }
      if (block.empty()) r.Fail("kind", "kind '" + m.kind + "' needs an ins block in the model");
    }
    for (int i = 0; i < ins->rows; ++i) {
      const auto col = out_.model.states.Find(block + "." + ins->states[static_cast<size_t>(i)]);
      if (!col) r.Fail("block", "block '" + block + "' has no state " + ins->states[i]);
      m.rows.push_back({{*col}, {ins->sign}});
    }
    white.assign(static_cast<size_t>(ins->rows), 0.0);
  } else if (r.Has("rows")) {
    if (r.Has("states") || r.Has("add"))
      r.Fail("rows", "give either rows or states/add, not both");
    const YAML::Node list = r.Get("rows");
    if (!list.IsSequence() || list.size() == 0)
      r.FailNode(list, "rows", "expected a non-empty list of mappings with states and add");
    for (size_t k = 0; k < list.size(); ++k) {
      MapReader rr(file_, list[k], r.Key("rows") + "[" + std::to_string(k + 1) + "]");
      double w = 0.0;
      m.rows.push_back(MeasurementRowOf(rr, &w));
      white.push_back(w);
      rr.Finish("a measurement row takes states and add");
    }
  } else {
    double w = 0.0;
    m.rows.push_back(MeasurementRowOf(r, &w));
    white.push_back(w);
  }
  const Eigen::Index rows = m.size();

  // Noise: R (SI units squared: one variance, a diagonal or the full matrix) or sigmas.
  const bool hv = ins && ins->horizontal_vertical;
  const std::string sigma_key = r.QuantityKey("sigma", false);
  const std::string h_key = hv ? r.QuantityKey("sigma_horizontal", false) : std::string();
  const std::string v_key = hv ? r.QuantityKey("sigma_vertical", false) : std::string();
  const bool any_sigma = !sigma_key.empty() || !h_key.empty() || !v_key.empty();
  if (r.Has("R") && any_sigma)
    r.Fail("R", "give either R or sigma" + std::string(hv ? "s" : "") + ", not both");
  if (r.Has("R")) {
    m.R = r.Covariance("R", rows);
    Eigen::LLT<Matrix> llt(m.R);
    if (llt.info() != Eigen::Success) r.Fail("R", "must be positive definite");
  } else {
    Vector sigma(rows);
    if (hv && (!h_key.empty() || !v_key.empty())) {
      if (!sigma_key.empty())
        r.Fail(sigma_key, "give either sigma or sigma_horizontal and sigma_vertical");
      if (h_key.empty()) r.Fail("sigma_horizontal", "missing (required with sigma_vertical)");
      if (v_key.empty()) r.Fail("sigma_vertical", "missing (required with sigma_horizontal)");
      const double sh = *r.Quantity("sigma_horizontal"), sv = *r.Quantity("sigma_vertical");
      if (!(sh > 0)) r.Fail(h_key, "must be > 0 (a standard deviation), got " + Num(sh));
      if (!(sv > 0)) r.Fail(v_key, "must be > 0 (a standard deviation), got " + Num(sv));
      sigma << sh, sh, sv;
    } else if (!sigma_key.empty()) {
      sigma = *r.VectorQuantity("sigma", rows);
      for (Eigen::Index i = 0; i < rows; ++i)
        if (!(sigma(i) > 0))
          r.Fail(sigma_key, "must be > 0 (a standard deviation), got " + Num(sigma(i)));
    } else {
      r.Fail(hv ? "sigma_horizontal" : "sigma",
             std::string("missing (the noise: ") +
                 (hv ? "sigma_horizontal and sigma_vertical, sigma or R)" : "sigma or R)"));
    }
    m.R = sigma.array().square().matrix().asDiagonal();
  }
  for (Eigen::Index i = 0; i < rows; ++i) m.R(i, i) += white[static_cast<size_t>(i)];

  // Schedule: a period (with start), explicit times, or both.
  MeasurementSchedule& s = m.schedule;
  const bool has_period = !r.QuantityKey("period", false).empty();
  if (!has_period && !r.Has("times"))
    r.Fail("period", "missing (a measurement needs period or times)");
  if (has_period) {
    s.period = *r.PositiveQuantity("period");
    s.start = r.Quantity("start").value_or(s.period);
    if (!(s.start >= 0))
      r.Fail(r.QuantityKey("start", false), "must be >= 0, got " + Num(s.start));
  } else {
    s.period = 0.0;
    s.start = 0.0;
    if (!r.QuantityKey("start", false).empty())
      r.Fail(r.QuantityKey("start", false), "start belongs to period (times are absolute)");
  }
  if (r.Has("times")) {
    const YAML::Node list = r.Get("times");
    if (!list.IsSequence() || list.size() == 0)
      r.FailNode(list, "times", "expected a non-empty list of times [s]");
    for (size_t k = 0; k < list.size(); ++k) {
      const double t = r.NumberOf(list[k], "times");
      if (!(t >= 0) || !std::isfinite(t))
        r.FailNode(list[k], "times",
                   "time " + std::to_string(k + 1) + " must be finite and >= 0, got " + Num(t));
      if (!s.times.empty() && !(t > s.times.back()))
        r.FailNode(list[k], "times",
                   "time " + std::to_string(k + 1) + " = " + Num(t) +
                       " does not increase (previous " + Num(s.times.back()) + ")");
      s.times.push_back(t);
    }
  }
  if (const auto stop = r.Quantity("stop")) {
    s.stop = *stop;
    if (!(s.stop >= s.start))
      r.Fail(r.QuantityKey("stop", false),
             "must be >= start (" + Num(s.start) + "), got " + Num(s.stop));
  }
  if (r.Has("outages")) {
    const YAML::Node list = r.Get("outages");
    if (!list.IsSequence())
      r.FailNode(list, "outages", std::string("expected a list of [t0, t1], got ") + KindOf(list));
    for (size_t k = 0; k < list.size(); ++k) {
      const YAML::Node o = list[k];
      const std::string which = "outage " + std::to_string(k + 1);
      if (!o.IsSequence() || o.size() != 2)
        r.FailNode(o, "outages", which + ": expected [t0, t1]");
      const double t0 = r.NumberOf(o[0], "outages"), t1 = r.NumberOf(o[1], "outages");
      if (t1 < t0)
        r.FailNode(o, "outages", which + ": t1 = " + Num(t1) + " is before t0 = " + Num(t0));
      s.outages.emplace_back(t0, t1);
    }
  }
  r.Finish("a measurement takes name, kind, block, states, add, rows, sigma (sigma_horizontal, "
           "sigma_vertical), R, period, start, times, stop, outages");
  out_.measurements.push_back(std::move(m));
}

}  // namespace covprop::model_file_internal

namespace covprop {

std::vector<std::string> MeasurementKinds() {
  std::vector<std::string> kinds{"states"};
  for (const auto& k : model_file_internal::kInsKinds) kinds.push_back(k.name);
  std::sort(kinds.begin(), kinds.end());
  return kinds;
}

}  // namespace covprop
