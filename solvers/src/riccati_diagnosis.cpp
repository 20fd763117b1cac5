// Why there is no stabilizing solution: the Popov-Belevitch-Hautus tests on the open loop
// (At, C, Qt) — an unstable or boundary mode whose eigenvectors C does not see, or a boundary
// mode whose left eigenvectors the noise Qt does not reach. Run only after a solve failed or
// ended near the boundary. docs/riccati.md#no-stabilizing-solution.
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

#include "covprop/solvers/internal/riccati.hpp"

extern "C" {
// LAPACK: eigenvalues with left and right eigenvectors.
void dgeev_(const char* jobvl, const char* jobvr, const int* n, double* a, const int* lda,
            double* wr, double* wi, double* vl, const int* ldvl, double* vr, const int* ldvr,
            double* work, const int* lwork, int* info, std::size_t jobvl_len,
            std::size_t jobvr_len);
}

namespace covprop::internal {

using Eigen::Index;
using CMatrix = Eigen::MatrixXcd;

namespace {

// Relative tolerances: the eigenvalue region (a boundary eigenvalue of a defective pair is
// only known to about sqrt(eps)), clusters of equal eigenvalues, the PBH rank tests.
constexpr double kBoundaryTol = 1e-8;
constexpr double kClusterTol = 1e-6;
constexpr double kRankTol = 1e-8;

// Column j of a dgeev eigenvector matrix as a complex vector (pairs stored as re, im columns).
Eigen::VectorXcd Eigenvector(const Matrix& V, const std::vector<double>& wi, Index j) {
  if (wi[j] == 0.0) return V.col(j).cast<std::complex<double>>();
  const bool first = wi[j] > 0.0;
  const Index re = first ? j : j - 1;
  Eigen::VectorXcd v(V.rows());
  for (Index i = 0; i < V.rows(); ++i)
    v(i) = {V(i, re), first ? V(i, re + 1) : -V(i, re + 1)};
  return v;
}

// Orthonormal basis of the span of the columns (rank-revealing QR).
CMatrix Basis(const CMatrix& V) {
  Eigen::ColPivHouseholderQR<CMatrix> qr(V);
  qr.setThreshold(1e-6);
  const Index r = std::max<Index>(qr.rank(), 1);
  const CMatrix Qfull = qr.householderQ();
  return Qfull.leftCols(r);
}

}  // namespace

std::vector<RiccatiMode> DiagnoseModes(const RiccatiProblem& pr) {
  std::vector<RiccatiMode> modes;
  const Index n = pr.n;
  if (n == 0) return modes;
  const Matrix& Aopen = pr.r_definite ? pr.At : pr.As;
  const Matrix& Qopen = pr.r_definite ? pr.Qt : pr.Qs;
  const Matrix& C = *pr.C;
  Matrix a = Aopen, vl(n, n), vr(n, n);
  std::vector<double> wr(n), wi(n);
  const int ni = static_cast<int>(n);
  int info = 0, lwork = -1;
  double query = 0.0;
  dgeev_("V", "V", &ni, a.data(), &ni, wr.data(), wi.data(), vl.data(), &ni, vr.data(), &ni,
         &query, &lwork, &info, 1, 1);
  lwork = std::max(static_cast<int>(query), 4 * ni);
  std::vector<double> work(lwork);
  dgeev_("V", "V", &ni, a.data(), &ni, wr.data(), wi.data(), vl.data(), &ni, vr.data(), &ni,
         work.data(), &lwork, &info, 1, 1);
  if (info != 0) return modes;

  const double s = pr.scale;
  const double c_norm = C.norm(), q_norm = Qopen.norm();
  std::vector<bool> done(n, false);
  for (Index j = 0; j < n; ++j) {
    const std::complex<double> l(wr[j], wi[j]);
    const double margin = pr.continuous ? l.real() / s : std::abs(l) - 1.0;
    if (done[j] || margin < -kBoundaryTol) continue;
    // The cluster of eigenvalues equal to l (a defective one splits by up to ~sqrt(eps)).
    std::vector<Index> members;
    std::complex<double> mean = 0.0;
    for (Index i = j; i < n; ++i) {
      const std::complex<double> li(wr[i], wi[i]);
      if (!done[i] && std::abs(li - l) <= kClusterTol * std::max(s, std::abs(l))) {
        members.push_back(i);
        mean += li;
        done[i] = true;
      }
    }
    mean /= static_cast<double>(members.size());
    const double mean_margin = pr.continuous ? mean.real() / s : std::abs(mean) - 1.0;
    const bool boundary = std::abs(mean_margin) <= kBoundaryTol;
    CMatrix Vr(n, members.size()), Vl(n, members.size());
    for (size_t k = 0; k < members.size(); ++k) {
      Vr.col(k) = Eigenvector(vr, wi, members[k]);
      Vl.col(k) = Eigenvector(vl, wi, members[k]);
    }
    RiccatiMode mode;
    mode.eigenvalue = mean;
    // Detectability: no vector of the eigenspace with C v = 0.
    const CMatrix Br = Basis(Vr);
    if (pr.p < Br.cols() || c_norm == 0.0) {
      mode.undetectable = true;
    } else {
      const CMatrix CV = C.cast<std::complex<double>>() * Br;
      const Eigen::JacobiSVD<CMatrix> svd(CV);
      mode.undetectable = svd.singularValues().minCoeff() <= kRankTol * c_norm;
    }
    // On the boundary: the noise must drive every left eigenvector (w^H Qt w > 0).
    if (boundary) {
      if (q_norm == 0.0) {
        mode.undriven = true;
      } else {
        const CMatrix Bl = Basis(Vl);
        const CMatrix H = Bl.adjoint() * Qopen.cast<std::complex<double>>() * Bl;
        const Eigen::SelfAdjointEigenSolver<CMatrix> es(H, Eigen::EigenvaluesOnly);
        mode.undriven = es.eigenvalues().minCoeff() <= kRankTol * q_norm;
      }
    }
    if (mode.undetectable || mode.undriven) modes.push_back(mode);
  }
  return modes;
}

}  // namespace covprop::internal
