#pragma once
/// \file
/// The row kernel of the head/diagonal-tail propagation step (internal; see BlockPropagator).
///
/// For rows i in [i0, i1) of a full symmetric P (column-major, n x n) it computes
/// \f[ \mathrm{next}_{ir} = (d_i d_r) P_{ir} \;\text{ for all } r, \qquad
///     T^T_{ik} = \sum_r P_{ir} \Phi_{H_k r} \;\text{ for all head rows } k, \f]
/// reading each P entry of the rows once (P_ir is read as P_ri, a contiguous column piece).
/// Compiled for AVX-512, AVX2+FMA and baseline x86-64, chosen once from the CPU.

#include <Eigen/Core>
#include <cstdint>

namespace covprop::internal {

struct TailKernelArgs {
  Eigen::Index n = 0;         ///< states
  Eigen::Index h = 0;         ///< head rows
  const double* P = nullptr;  ///< n x n, full symmetric, column-major
  double* next = nullptr;     ///< n x n output, column-major
  const double* phi_h = nullptr;  ///< h x n, column-major: phi_h[r * h + k] = Phi(H_k, r)
  const double* d = nullptr;      ///< n: Phi_ii on tail states, 0 on head states
  double* tt = nullptr;           ///< n x h, column-major: tt[k * n + i] = T^T(i, k)
};

/// Computes rows [i0, i1) over the columns r in [r0, r1) (tt accumulates across calls with
/// increasing r0, starting at r0 = 0); returns false when a written entry of `next` is not finite.
using TailRowsKernel = bool (*)(const TailKernelArgs& args, Eigen::Index i0, Eigen::Index i1,
                                Eigen::Index r0, Eigen::Index r1);

/// The fastest variant this CPU runs (decided once).
TailRowsKernel SelectTailRowsKernel();
/// "avx512", "avx2" or "baseline": the variant SelectTailRowsKernel() returns.
const char* TailRowsKernelName();
/// Rows per vector of that variant (8, 4 or 2): callers split work at multiples of it.
Eigen::Index TailRowsKernelLanes();

}  // namespace covprop::internal
