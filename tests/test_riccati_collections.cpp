// Hard examples of SLICOT's CAREX / DAREX collections (BB01AD / BB02AD;
// docs/riccati.md#carex-and-darex), generated here from their documented formulas, solved by
// `auto` in the filter form (F = A^T, C = B^T of the collection's regulator equation) and held
// to the goal: within 10x of the better of SB02OD and SciPy. The reference figures are those of
// the sweep table in docs/riccati.md (covprop-riccati-collections + benchmarks/scipy_riccati.py),
// measured with SLICOT 5.7 and SciPy 1.10; the exact solutions are the collections' closed forms.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "covprop/solvers/riccati.hpp"

namespace covprop {
namespace {

constexpr double kEps = 2.220446049250313e-16;

// The goal: covprop's error at most 10x the better reference (never below rounding).
double Goal(double best_reference) { return 10.0 * std::max(best_reference, kEps); }

double ForwardError(const Matrix& P, const Matrix& X) { return (P - X).norm() / X.norm(); }

// Relative residual of the regulator equation (docs/conventions.md terms), in long double.
double RegulatorResidual(bool continuous, const Matrix& A, const Matrix& B, const Matrix& Q,
                         const Matrix& R, const Matrix& X) {
  using L = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  const L a = A.cast<long double>(), b = B.cast<long double>(), q = Q.cast<long double>(),
          r = R.cast<long double>(), x = X.cast<long double>();
  if (continuous) {
    const L ax = a.transpose() * x, w = x * b;
    const L gain = w * r.partialPivLu().solve(L(w.transpose()));
    const L res = ax + ax.transpose() - gain + q;
    return static_cast<double>(res.norm() / (2 * ax.norm() + gain.norm() + q.norm()));
  }
  const L axa = a.transpose() * x * a, w = a.transpose() * x * b;
  const L gain = w * L(r + b.transpose() * x * b).partialPivLu().solve(L(w.transpose()));
  const L res = axa - x - gain + q;
  return static_cast<double>(res.norm() / (axa.norm() + gain.norm() + q.norm() + x.norm()));
}

struct Regulator {
  bool continuous = true;
  Matrix A, B, Q, R;
};

RiccatiSummary SolveFilterForm(const Regulator& g, Matrix* P) {
  const EquationKind kind = g.continuous ? EquationKind::kContinuous : EquationKind::kDiscrete;
  return SolveRiccati(kind, g.A.transpose(), g.B.transpose(), g.Q, g.R, P);
}

// CAREX 2.4 (Bai/Qian 1994): ill-conditioned Hamiltonian as eps -> 0; exact X.
TEST(RiccatiCollections, Carex24NearBoundaryForwardError) {
  // eps and the better of SB02OD / SciPy's forward error at it.
  const double cases[][2] = {{1e-4, 4.1e-16}, {1e-5, 4.7e-16}, {1e-6, 1.1e-16}, {1e-7, 5.4e-11}};
  for (const auto& [eps, best] : cases) {
    Regulator g;
    g.A = Matrix::Constant(2, 2, 1.0);
    g.A.diagonal().setConstant(eps + 1.0);
    g.B = Matrix::Identity(2, 2);
    g.R = Matrix::Identity(2, 2);
    g.Q = eps * eps * Matrix::Identity(2, 2);
    const double t = eps + 1.0;
    const double x11 = (2.0 * t + std::sqrt(2.0) * (std::sqrt(t * t + 1.0) + eps)) / 2.0;
    Matrix X(2, 2);
    X << x11, x11 / (x11 - t), x11 / (x11 - t), x11;
    Matrix P;
    const RiccatiSummary s = SolveFilterForm(g, &P);
    ASSERT_EQ(s.status, Status::kSuccess) << "eps " << eps << ": " << s.message;
    EXPECT_LE(ForwardError(P, X), Goal(best)) << "eps " << eps << ", method " << ToString(s.method);
  }
}

// CAREX 2.6 (Petkov et al. 1987): increasingly badly scaled Hamiltonian; exact X = V D V.
Regulator Carex26(double eps, Matrix* X) {
  const Matrix V = Matrix::Identity(3, 3) - (2.0 / 3.0) * Matrix::Constant(3, 3, 1.0);
  Regulator g;
  g.A = V * Eigen::Vector3d(eps, 2 * eps, 3 * eps).asDiagonal() * V;
  g.B = Matrix::Identity(3, 3);
  g.R = eps * Matrix::Identity(3, 3);
  g.Q = V * Eigen::Vector3d(1.0 / eps, 1.0, eps).asDiagonal() * V;
  g.Q = (0.5 * (g.Q + g.Q.transpose())).eval();
  const double e2 = eps * eps;
  const Eigen::Vector3d x(e2 + std::sqrt(e2 * e2 + 1.0), 2 * e2 + std::sqrt(4 * e2 * e2 + eps),
                          3 * e2 + eps * std::sqrt(9 * e2 + 1.0));
  *X = V * x.asDiagonal() * V;
  return g;
}

// At eps = 1e8 ||X|| = 7.5e16 and G = 1e-8 I: unscaled, the Schur vectors' Z11 (about 1 / ||X||
// of Z21) is rounding noise and doubling breaks down (I + G_k H_k tends to I + Y X with Y the
// dual solution, 2e16: singular to working precision, whatever the scaling); the state scaling
// (docs/riccati.md#scaling) lets schur solve it to SB02OD's level.
TEST(RiccatiCollections, Carex26BadlyScaledForwardError) {
  // eps and the better of SB02OD / SciPy's forward error at it (SciPy: 1.1e-2, not stabilizing).
  const double cases[][2] = {{1e7, 2.1e-15}, {1e8, 6.8e-16}};
  for (const auto& [eps, best] : cases) {
    Matrix X, P;
    const Regulator g = Carex26(eps, &X);
    const RiccatiSummary s = SolveFilterForm(g, &P);
    ASSERT_EQ(s.status, Status::kSuccess) << "eps " << eps << ": " << s.message;
    EXPECT_LE(ForwardError(P, X), Goal(best)) << "eps " << eps << ", " << ToString(s.method);
    // Stabilizing: the closed loop's eigenvalues are -sqrt(a_i^2 + g q_i), about -i eps.
    ASSERT_EQ(s.closed_loop_eigenvalues.size(), 3);
    EXPECT_LT(s.spectral_abscissa, -0.5 * eps);
    const Matrix K = RiccatiGain(EquationKind::kContinuous, g.A.transpose(), g.B.transpose(), g.R, P);
    const Eigen::VectorXcd l = Matrix(g.A.transpose() - K * g.B.transpose()).eigenvalues();
    EXPECT_LT(l.real().maxCoeff(), -0.5 * eps) << l.transpose();
    EXPECT_LE(RegulatorResidual(true, g.A, g.B, g.Q, g.R, P), 1e-15);
  }
}

// Without the scaling the same example is refused, and as a numerical failure: no mode rules a
// stabilizing solution out, so the refusal must not claim there is none.
TEST(RiccatiCollections, Carex26UnscaledIsANumericalFailureNotANoSolution) {
  Matrix X, P;
  const Regulator g = Carex26(1e8, &X);
  RiccatiOptions o;
  o.balance = false;
  const RiccatiSummary s = SolveRiccati(EquationKind::kContinuous, g.A.transpose(),
                                        g.B.transpose(), g.Q, g.R, &P, o);
  EXPECT_EQ(s.status, Status::kNumericalFailure) << s.message;
  EXPECT_TRUE(s.modes.empty());
  EXPECT_EQ(s.message.find("no stabilizing solution:"), std::string::npos) << s.message;
}

// CAREX 2.7 (Chow/Kokotovic 1976, tape drive) at eps = 1e-8: a stable mode that C does not see
// next to entries of 1e8. No exact X; SB02OD reaches residual 1.5e-7, SciPy 6.9e-10.
TEST(RiccatiCollections, Carex27StiffStableUndetectableModeIsSolved) {
  const double eps = 1e-8, best = 6.9e-10;
  Regulator g;
  g.A = Matrix::Zero(4, 4);
  g.A(0, 1) = 0.4;
  g.A(1, 2) = 0.345;
  g.A(2, 1) = -0.524 / eps;
  g.A(2, 2) = -0.465 / eps;
  g.A(2, 3) = 0.262 / eps;
  g.A(3, 3) = -1.0 / eps;
  g.B = Matrix::Zero(4, 1);
  g.B(3, 0) = 1.0 / eps;
  Matrix C = Matrix::Zero(2, 4);
  C(0, 0) = 1.0;
  C(1, 2) = 1.0;
  g.Q = C.transpose() * C;
  g.R = Matrix::Identity(1, 1);
  Matrix P;
  const RiccatiSummary s = SolveFilterForm(g, &P);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_LT(s.spectral_abscissa, 0.0);
  EXPECT_LE(RegulatorResidual(true, g.A, g.B, g.Q, g.R, P), Goal(best));
}

// CAREX 3.2 (Laub 1979, Ex. 5): circulant A = -2I + cyclic neighbours, B = C = Q = R = I; the
// exact X is the circulant with eigenvalues lambda + sqrt(lambda^2 + 1) of A's lambda.
TEST(RiccatiCollections, Carex32CirculantForwardError) {
  const int n = 16;
  const double best = 2.9e-15;  // SciPy (SB02OD: 3.0e-15)
  Regulator g;
  g.A = -2.0 * Matrix::Identity(n, n);
  for (int i = 0; i < n; ++i) {
    g.A(i, (i + 1) % n) = 1.0;
    g.A((i + 1) % n, i) = 1.0;
  }
  g.B = g.Q = g.R = Matrix::Identity(n, n);
  Matrix X(n, n);
  for (int j = 0; j < n; ++j)
    for (int k = 0; k < n; ++k) {
      double sum = 0.0;
      for (int i = 0; i < n; ++i) {
        const double theta = 2.0 * std::numbers::pi * i / n;
        const double lambda = -2.0 + 2.0 * std::cos(theta);
        sum += (lambda + std::sqrt(lambda * lambda + 1.0)) * std::cos(theta * (j - k));
      }
      X(j, k) = sum / n;
    }
  Matrix P;
  const RiccatiSummary s = SolveFilterForm(g, &P);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_LE(ForwardError(P, X), Goal(best));
}

// CAREX 2.8 (Arnold/Laub 1984, Ex. 2) at eps = 1e-8: closed-loop eigenvalues -+1e-8 +- i, which
// neither reference solves (SB02OD info 5, SciPy refuses): a refusal naming the modes.
TEST(RiccatiCollections, Carex28BoundaryIsRefusedNamingTheModes) {
  const double eps = 1e-8;
  Regulator g;
  g.A = Matrix::Zero(4, 4);
  g.A << -eps, 1, 0, 0, -1, -eps, 0, 0, 0, 0, eps, 1, 0, 0, -1, eps;
  g.B = Matrix::Ones(4, 1);
  Matrix C = Matrix::Ones(4, 4).triangularView<Eigen::Upper>();
  C = C.topRows(1).eval();
  g.Q = C.transpose() * C;
  g.R = Matrix::Identity(1, 1);
  Matrix P;
  const RiccatiSummary s = SolveFilterForm(g, &P);
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  EXPECT_FALSE(s.modes.empty());
  EXPECT_NE(s.message.find("no stabilizing solution"), std::string::npos) << s.message;
}

// DAREX 2.3 (increasingly badly scaled as eps -> oo), eps = 1e6: X = diag(1, 1 + eps^2).
TEST(RiccatiCollections, Darex23BadlyScaledForwardError) {
  const double eps = 1e6, best = 8.5e-16;  // SciPy (SB02OD: 5.8e-6)
  Regulator g;
  g.continuous = false;
  g.A = Matrix::Zero(2, 2);
  g.A(0, 1) = eps;
  g.B = Matrix::Zero(2, 1);
  g.B(1, 0) = 1.0;
  g.Q = Matrix::Identity(2, 2);
  g.R = Matrix::Identity(1, 1);
  Matrix X = Matrix::Zero(2, 2);
  X(0, 0) = 1.0;
  X(1, 1) = 1.0 + eps * eps;
  Matrix P;
  const RiccatiSummary s = SolveFilterForm(g, &P);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_LE(ForwardError(P, X), Goal(best));
}

// DAREX 4.1 (Pappas et al. 1980, Ex. 3), n = 50: A the upper shift, B = e_n, Q = I, R = 1;
// X = diag(1, ..., n).
TEST(RiccatiCollections, Darex41ShiftForwardError) {
  const int n = 50;
  const double best = 3.5e-14;  // SB02OD (SciPy: 2.6e-13)
  Regulator g;
  g.continuous = false;
  g.A = Matrix::Zero(n, n);
  for (int i = 0; i + 1 < n; ++i) g.A(i, i + 1) = 1.0;
  g.B = Matrix::Zero(n, 1);
  g.B(n - 1, 0) = 1.0;
  g.Q = Matrix::Identity(n, n);
  g.R = Matrix::Identity(1, 1);
  Matrix X = Matrix::Zero(n, n);
  for (int i = 0; i < n; ++i) X(i, i) = i + 1.0;
  Matrix P;
  const RiccatiSummary s = SolveFilterForm(g, &P);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_LE(ForwardError(P, X), Goal(best));
}

}  // namespace
}  // namespace covprop
