/// \file
/// Stacking the blocks: each `blocks:` entry built by its type's builder, its outputs selected,
/// its initial covariance read, and appended block-diagonally to the model.

#include <algorithm>
#include <stdexcept>

#include "model_file_assembler.hpp"

namespace covprop::model_file_internal {

void KeepOutputs(const std::vector<Eigen::Index>& rows, LinearModel* model,
                 std::vector<std::string>* output_units) {
  const LinearModel& m = *model;
  const Eigen::Index k = static_cast<Eigen::Index>(rows.size());
  Matrix H(k, m.F.rows()), R(k, k);
  std::vector<std::string> names, units;
  for (Eigen::Index a = 0; a < k; ++a) {
    H.row(a) = m.H.row(rows[a]);
    for (Eigen::Index b = 0; b < k; ++b) R(a, b) = m.R(rows[a], rows[b]);
    names.push_back(m.output_names[static_cast<size_t>(rows[a])]);
    units.push_back((*output_units)[static_cast<size_t>(rows[a])]);
  }
  model->H = std::move(H);
  model->R = std::move(R);
  model->output_names = std::move(names);
  *output_units = std::move(units);
}

Assembler::Assembler(std::string file) : file_(std::move(file)) {
  LinearModel& M = out_.model;
  M.F = Matrix(0, 0);
  M.G = Matrix(0, 0);
  M.Qc = Matrix(0, 0);
  M.H = Matrix(0, 0);
  M.R = Matrix(0, 0);
  out_.P0 = Matrix(0, 0);
  out_.source = file_;
}

void Assembler::Block(MapReader& r) {
  const std::string name = r.String("name");
  if (!ValidName(name))
    r.Fail("name", "'" + name + "' is not a valid name (letters, digits, '_', '-', inner dots)");
  for (const Placed& p : placed_)
    if (p.name == name) r.Fail("name", "block '" + name + "' is named twice");
  r.SetPath(name);
  const std::string type = r.String("type");
  const auto it = Builders().find(type);
  if (it == Builders().end())
    r.Fail("type", "unknown block type '" + type + "' (known: " + JoinTypes() + ")");
  if (out_.discrete && type != "custom" && type != "ar")
    r.Fail("type", "a discrete model (time: discrete) takes custom and ar blocks only");
  BlockContext ctx{name, out_.discrete};
  BlockPart part;
  try {
    part = it->second(r, ctx);
  } catch (const InputError& e) {
    if (!e.file().empty()) throw;  // the readers' own FILE:LINE message, as it is
    r.Fail("type", e.what());      // a library check the readers did not anticipate
  } catch (const std::invalid_argument& e) {
    r.Fail("type", e.what());
  }
  SelectOutputs(r, &part);
  InitialCovariance(r, &part);
  r.Finish("block type '" + type + "'");
  Append(name, type, part, r.line());
}

void Assembler::SelectOutputs(MapReader& r, BlockPart* part) {
  if (!r.Has("outputs")) return;
  const YAML::Node node = r.Get("outputs");
  std::vector<std::string> keep;
  if (node.IsScalar() && node.Scalar() == "all") return;
  if (!(node.IsScalar() && node.Scalar() == "none")) {
    if (!node.IsSequence()) r.FailNode(node, "outputs", "expected all, none or a list of names");
    keep = r.Strings("outputs");
  }
  const LinearModel& m = part->model;
  std::vector<Eigen::Index> rows;
  for (const std::string& name : keep) {
    const auto it = std::find(m.output_names.begin(), m.output_names.end(), name);
    if (it == m.output_names.end()) {
      std::string have;
      for (const std::string& o : m.output_names) have += (have.empty() ? "" : ", ") + o;
      r.Fail("outputs", "the block has no output '" + name + "' (it has: " +
                            (have.empty() ? "none" : have) + ")");
    }
    rows.push_back(it - m.output_names.begin());
  }
  KeepOutputs(rows, &part->model, &part->output_units);
}

void Assembler::InitialCovariance(MapReader& r, BlockPart* part) {
  const Eigen::Index n = static_cast<Eigen::Index>(part->local_names.size());
  if (r.Has("P0") && r.Has("initial_sigma"))
    r.Fail("initial_sigma", "give either P0 or initial_sigma, not both");
  if (r.Has("P0")) part->P0 = r.Covariance("P0", n);
  if (r.Has("initial_sigma")) {
    const Vector s = r.VectorValue("initial_sigma", n);
    if (s.size() > 0 && s.minCoeff() < 0.0)
      r.Fail("initial_sigma", "a standard deviation must be >= 0");
    part->P0 = s.array().square().matrix().asDiagonal();
  }
}

void Assembler::Append(const std::string& block, const std::string& type, BlockPart& part,
                       long line) {
  LinearModel& M = out_.model;
  const LinearModel& B = part.model;
  const Eigen::Index n0 = M.F.rows(), m0 = M.G.cols(), p0 = M.H.rows();
  const Eigen::Index n = B.F.rows(), m = B.G.cols(), p = B.H.rows();
  try {
    M.states.AddBlock(block, part.local_names);
  } catch (const std::invalid_argument& e) {
    FailAt(file_, line, "name", e.what());
  }
  auto grow = [](const Matrix& a, const Matrix& b, Eigen::Index r0, Eigen::Index c0,
                 Eigen::Index r1, Eigen::Index c1) {
    Matrix out = Matrix::Zero(r0 + r1, c0 + c1);
    // Only non-empty corners: a corner of an empty matrix offsets its null data pointer (UB).
    if (r0 > 0 && c0 > 0) out.topLeftCorner(r0, c0) = a;
    if (r1 > 0 && c1 > 0) out.bottomRightCorner(r1, c1) = b;
    return out;
  };
  M.F = grow(M.F, B.F, n0, n0, n, n);
  M.G = grow(M.G, B.G, n0, m0, n, m);
  M.Qc = grow(M.Qc, B.Qc, m0, m0, m, m);
  M.H = grow(M.H, B.H, p0, n0, p, n);
  M.R = grow(M.R, B.R, p0, p0, p, p);
  out_.P0 = grow(out_.P0, part.P0, n0, n0, n, n);
  for (const std::string& w : B.noise_names) M.noise_names.push_back(block + "." + w);
  for (const std::string& z : B.output_names) M.output_names.push_back(block + "." + z);
  part.units.resize(static_cast<size_t>(n));
  part.output_units.resize(static_cast<size_t>(p));
  out_.state_units.insert(out_.state_units.end(), part.units.begin(), part.units.end());
  out_.output_units.insert(out_.output_units.end(), part.output_units.begin(),
                           part.output_units.end());
  ModelFileBlock info;
  info.name = block;
  info.type = type;
  info.offset = n0;
  info.size = n;
  info.noise_offset = m0;
  info.num_noises = m;
  info.line = line;
  out_.blocks.push_back(info);
  Placed placed{block, type, n0, n, p0, p, part.white_noise_psd};
  if (part.ins) ins_links_.emplace_back(placed_.size(), *part.ins);
  placed_.push_back(placed);
}

void Assembler::FinishModel(long line) {
  if (out_.model.H.rows() == 0) out_.model.H = Matrix(0, out_.model.F.rows());
  try {
    out_.model.Validate();
  } catch (const std::invalid_argument& e) {
    FailAt(file_, line, "blocks", e.what());
  }
}

}  // namespace covprop::model_file_internal
