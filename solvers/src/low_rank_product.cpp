/// \file
/// The sparse times dense product of the low-rank solvers (internal/lr_sparse_product.hpp).
///
/// Why not Eigen's `S * X`: for a column-major S it makes one pass over all of S per column of
/// X, so the 237-column products A Z, E Z of the exact residual (rail 20209) read S 237 times.
/// Here up to 8 columns go per pass, accumulated in a row-major n x 8 panel (one cache line per
/// row). Every entry is the same sum in the same order as Eigen's loop (j ascending, the
/// entries of column j in storage order), so the results are bitwise identical.

#include <algorithm>
#include <vector>

#include "covprop/solvers/internal/lr_sparse_product.hpp"

namespace covprop::internal::lr {

namespace {

template <int W>
void SparsePanelProduct(const SparseMatrix& S, const Eigen::Ref<const Matrix>& X,
                        Eigen::Index c0, double* panel, Eigen::Ref<Matrix>& Y) {
  const Eigen::Index rows = S.rows(), inner_cols = S.outerSize();
  const auto* outer = S.outerIndexPtr();
  const auto* inner = S.innerIndexPtr();
  const double* values = S.valuePtr();
  std::fill(panel, panel + rows * W, 0.0);
  const double* x[W];
  for (int c = 0; c < W; ++c) x[c] = X.col(c0 + c).data();
  for (Eigen::Index j = 0; j < inner_cols; ++j) {
    double xj[W];
    for (int c = 0; c < W; ++c) xj[c] = x[c][j];
    for (auto p = outer[j]; p < outer[j + 1]; ++p) {
      const double v = values[p];
      double* y = panel + static_cast<Eigen::Index>(inner[p]) * W;
      for (int c = 0; c < W; ++c) y[c] += v * xj[c];
    }
  }
  for (int c = 0; c < W; ++c) {
    double* yc = Y.col(c0 + c).data();
    for (Eigen::Index i = 0; i < rows; ++i) yc[i] = panel[i * W + c];
  }
}

}  // namespace

void SparseTimesDense(const SparseMatrix& S, const Eigen::Ref<const Matrix>& X,
                      Eigen::Ref<Matrix> Y) {
  if (!S.isCompressed()) {
    Y.noalias() = S * X;
    return;
  }
  constexpr int kWidth = 8;
  const Eigen::Index k = X.cols();
  std::vector<double> panel(static_cast<std::size_t>(S.rows()) * kWidth);
  for (Eigen::Index c0 = 0; c0 < k; c0 += kWidth) {
    switch (std::min<Eigen::Index>(kWidth, k - c0)) {
      case 8: SparsePanelProduct<8>(S, X, c0, panel.data(), Y); break;
      case 7: SparsePanelProduct<7>(S, X, c0, panel.data(), Y); break;
      case 6: SparsePanelProduct<6>(S, X, c0, panel.data(), Y); break;
      case 5: SparsePanelProduct<5>(S, X, c0, panel.data(), Y); break;
      case 4: SparsePanelProduct<4>(S, X, c0, panel.data(), Y); break;
      case 3: SparsePanelProduct<3>(S, X, c0, panel.data(), Y); break;
      case 2: SparsePanelProduct<2>(S, X, c0, panel.data(), Y); break;
      default: SparsePanelProduct<1>(S, X, c0, panel.data(), Y); break;
    }
  }
}

}  // namespace covprop::internal::lr
