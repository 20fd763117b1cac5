/// \file
/// The `custom` block: explicit F, G, Qc (or Qd), H, R
/// (docs/model-files.md#custom-explicit-matrices).

#include "model_file_blocks.hpp"

namespace covprop::model_file_internal {

BlockPart BuildCustom(MapReader& r, const BlockContext& ctx) {
  BlockPart part;
  part.local_names = r.Strings("states");
  const Eigen::Index n = static_cast<Eigen::Index>(part.local_names.size());
  if (n == 0) r.Fail("states", "a custom block needs at least one state");
  LinearModel& m = part.model;
  m.F = r.MatrixValue("F", n, n);
  if (r.Has("G")) {
    m.G = r.MatrixValue("G");
    if (m.G.rows() != n)
      r.Fail("G", "has " + std::to_string(m.G.rows()) + " rows, the block has " +
                      std::to_string(n) + " states");
  } else {
    m.G = Matrix::Identity(n, n);
  }
  const Eigen::Index q = m.G.cols();
  const char* q_key = ctx.discrete ? "Qd" : "Qc";
  if (ctx.discrete && r.Has("Qc")) r.Fail("Qc", "a discrete model (time: discrete) takes Qd");
  if (!ctx.discrete && r.Has("Qd"))
    r.Fail("Qd", "a continuous model takes Qc (write time: discrete for Qd)");
  m.Qc = r.Has(q_key) ? r.Covariance(q_key, q) : Matrix::Zero(q, q);
  if (r.Has("noises")) {
    m.noise_names = r.Strings("noises");
    if (static_cast<Eigen::Index>(m.noise_names.size()) != q)
      r.Fail("noises", std::to_string(m.noise_names.size()) + " names for " +
                           std::to_string(q) + " noise inputs (columns of G)");
  } else {
    for (Eigen::Index k = 0; k < q; ++k) m.noise_names.push_back("w" + std::to_string(k + 1));
  }
  if (r.Has("H")) {
    m.H = r.MatrixValue("H");
    if (m.H.cols() != n)
      r.Fail("H", "has " + std::to_string(m.H.cols()) + " columns, the block has " +
                      std::to_string(n) + " states");
  } else {
    m.H = Matrix(0, n);
  }
  const Eigen::Index p = m.H.rows();
  if (r.Has("R") && p == 0) r.Fail("R", "given without H");
  m.R = r.Has("R") ? r.Covariance("R", p) : Matrix::Zero(p, p);
  if (r.Has("output_names")) {
    m.output_names = r.Strings("output_names");
    if (static_cast<Eigen::Index>(m.output_names.size()) != p)
      r.Fail("output_names", std::to_string(m.output_names.size()) + " names for " +
                                 std::to_string(p) + " rows of H");
  } else {
    for (Eigen::Index k = 0; k < p; ++k) m.output_names.push_back("z" + std::to_string(k + 1));
  }
  part.P0 = Matrix::Zero(n, n);
  part.units.assign(static_cast<size_t>(n), "");
  if (r.Has("units")) {
    part.units = r.Strings("units");
    if (static_cast<Eigen::Index>(part.units.size()) != n)
      r.Fail("units", std::to_string(part.units.size()) + " units for " + std::to_string(n) +
                          " states");
  }
  part.output_units.assign(static_cast<size_t>(p), "");
  return part;
}

}  // namespace covprop::model_file_internal
