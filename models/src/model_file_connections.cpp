/// \file
/// Connecting the stacked blocks: ins blocks driven by their sensor blocks (eq. 4.81 with the
/// sensitivity matrices), couplings (eq. 4.81) and model-level outputs (eq. 4.87).

#include <algorithm>

#include "model_file_assembler.hpp"

namespace covprop::model_file_internal {

void Assembler::Links() {
  for (const auto& [nav_index, link] : ins_links_) {
    const Placed& nav = placed_[nav_index];
    const double weight = 1.0 / static_cast<double>(link.imus.size());
    for (const InsLink::Imu& imu : link.imus) {
      const Placed& a = Sensor(imu.accel, "accelerometer", imu);
      const Placed& g = Sensor(imu.gyro, "gyroscope", imu);
      const NavDynamics& d = link.dynamics;
      LinearModel& M = out_.model;
      // eq. 4.81: the sensor errors drive dv (C_b^n Delta) and psi (-C_b^n eps).
      M.F.block(nav.offset, a.offset, kNavStateCount, kAccelParameterCount) +=
          weight * d.F_accel;
      M.F.block(nav.offset, g.offset, kNavStateCount, kGyroParameterCount) += weight * d.F_gyro;
      Matrix Gw = Matrix::Zero(M.F.rows(), 6);
      Gw.block(nav.offset + 3, 0, 3, 3) = weight * d.C_bn;
      Gw.block(nav.offset + 6, 3, 3, 3) = -weight * d.C_bn;
      Vector q(6);
      q << Vector::Constant(3, a.white_noise_psd), Vector::Constant(3, g.white_noise_psd);
      AppendNoises(Gw, q.asDiagonal(),
                   {a.name + ".vrw.x", a.name + ".vrw.y", a.name + ".vrw.z",
                    g.name + ".arw.x", g.name + ".arw.y", g.name + ".arw.z"});
      drop_outputs_.insert(a.name);
      drop_outputs_.insert(g.name);
    }
  }
  DropSensorOutputs();
}

void Assembler::AppendNoises(const Matrix& Gw, const Matrix& Qw,
                             const std::vector<std::string>& names) {
  LinearModel& M = out_.model;
  const Eigen::Index m0 = M.G.cols(), k = Gw.cols();
  Matrix G(M.G.rows(), m0 + k);
  G << M.G, Gw;
  Matrix Q = Matrix::Zero(m0 + k, m0 + k);
  Q.topLeftCorner(m0, m0) = M.Qc;
  Q.bottomRightCorner(k, k) = Qw;
  M.G = std::move(G);
  M.Qc = std::move(Q);
  M.noise_names.insert(M.noise_names.end(), names.begin(), names.end());
}

/// Sensor blocks named by an ins block feed the navigation errors; their stand-alone outputs
/// (Delta, eps at the block's own specific force) would duplicate that and are dropped.
void Assembler::DropSensorOutputs() {
  LinearModel& M = out_.model;
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < M.H.rows(); ++i) {
    bool drop = false;
    for (const Placed& p : placed_)
      if (drop_outputs_.count(p.name) && i >= p.out_offset && i < p.out_offset + p.out_size)
        drop = true;
    if (!drop) keep.push_back(i);
  }
  if (static_cast<Eigen::Index>(keep.size()) == M.H.rows()) return;
  KeepOutputs(keep, &M, &out_.output_units);
}

const Placed& Assembler::Sensor(const std::string& name, const std::string& type,
                                const InsLink::Imu& imu) {
  for (const Placed& p : placed_)
    if (p.name == name) {
      if (p.type != type)
        FailAt(file_, imu.line, imu.key,
               "block '" + name + "' is of type " + p.type + ", needs " + type);
      if (linked_.count(name))
        FailAt(file_, imu.line, imu.key, "block '" + name + "' drives an ins block already");
      linked_.insert(name);
      return p;
    }
  FailAt(file_, imu.line, imu.key, "no block named '" + name + "'");
}

void Assembler::Coupling(MapReader& r) {
  Matrix& F = out_.model.F;
  if (r.Has("F")) {
    const Placed& from = BlockNamed(r, "from");
    const Placed& to = BlockNamed(r, "to");
    F.block(to.offset, from.offset, to.size, from.size) +=
        r.MatrixValue("F", to.size, from.size);
  } else if (r.Has("from_output")) {
    const Eigen::Index row = OutputRow(r, "from_output", r.String("from_output"));
    const Eigen::Index to = StateIndex(r, "to");
    F.row(to) += r.Number("gain", 1.0) * out_.model.H.row(row);
  } else {
    const Eigen::Index from = StateIndex(r, "from");
    const Eigen::Index to = StateIndex(r, "to");
    F(to, from) += r.Number("gain");
  }
  r.Finish("a coupling takes from, to and gain (states), from, to and F (blocks), or "
           "from_output, to and gain");
}

void Assembler::Output(MapReader& r) {
  const std::string name = r.String("name");
  if (!ValidName(name)) r.Fail("name", "'" + name + "' is not a valid name");
  for (const std::string& existing : out_.model.output_names)
    if (existing == name) r.Fail("name", "output '" + name + "' is named twice");
  const Eigen::Index n = out_.model.F.rows();
  Vector h = Vector::Zero(n);
  if (!r.Has("states") && !r.Has("add"))
    r.Fail("states", "missing (an output needs states, add or both)");
  if (r.Has("states")) {
    MapReader terms(file_, r.Get("states"), r.Key("states"));
    for (const std::string& state : terms.KeyNames()) {
      const auto i = out_.model.states.Find(state);
      if (!i) terms.Fail(state, "no state named '" + state + "'");
      h(*i) += terms.Number(state);
    }
  }
  double R = 0.0;
  if (r.Has("add"))
    for (const std::string& o : r.Strings("add")) {
      const Eigen::Index row = OutputRow(r, "add", o);
      h += out_.model.H.row(row).transpose();  // eq. 4.87: coloured measurement noise
      R += out_.model.R(row, row);
    }
  if (r.Has("R")) {
    const double v = r.Number("R");
    if (v < 0.0) r.Fail("R", "negative variance " + Num(v));
    R += v;
  }
  const std::string unit = r.String("units", "");
  r.Finish("an output takes name, states, add, R, units");
  LinearModel& M = out_.model;
  const Eigen::Index p = M.H.rows();
  Matrix H(p + 1, n);
  H << M.H, h.transpose();
  Matrix Rm = Matrix::Zero(p + 1, p + 1);
  Rm.topLeftCorner(p, p) = M.R;
  Rm(p, p) = R;
  M.H = std::move(H);
  M.R = std::move(Rm);
  M.output_names.push_back(name);
  out_.output_units.push_back(unit);
}

const Placed& Assembler::BlockNamed(MapReader& r, const std::string& key) {
  const std::string name = r.String(key);
  for (const Placed& p : placed_)
    if (p.name == name) return p;
  r.Fail(key, "no block named '" + name + "'");
}

Eigen::Index Assembler::StateIndex(MapReader& r, const std::string& key) {
  const std::string name = r.String(key);
  const auto i = out_.model.states.Find(name);
  if (!i) r.Fail(key, "no state named '" + name + "'");
  return *i;
}

Eigen::Index Assembler::OutputRow(MapReader& r, const std::string& key,
                                  const std::string& name) {
  const auto& names = out_.model.output_names;
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) r.Fail(key, "no output named '" + name + "'");
  return it - names.begin();
}

}  // namespace covprop::model_file_internal
