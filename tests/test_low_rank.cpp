// Low-rank ADI (covprop/solvers/low_rank.hpp) against the dense solvers, on finite-difference
// convection-diffusion operators built here and on the Oberwolfach rail model (n = 371, with E;
// tests/data/rail371), plus the residual formula and the failure paths.

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/SparseCore>

#include "covprop/core/cancel.hpp"
#include "covprop/core/matrix_market.hpp"
#include "covprop/solvers/low_rank.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using Triplets = std::vector<Eigen::Triplet<double>>;

SparseMatrix FromTriplets(Eigen::Index n, const Triplets& t) {
  SparseMatrix M(n, n);
  M.setFromTriplets(t.begin(), t.end());
  M.makeCompressed();
  return M;
}

// Centered finite differences of  u_t = lap(u) - v . grad(u)  on the unit square, N x N
// interior points, Dirichlet boundary: A = (1/h^2) 5-point Laplacian - convection. Cell Peclet
// numbers v h / 2 > 1 make the eigenvalues complex.
SparseMatrix ConvectionDiffusion(int N, double vx, double vy) {
  const double h = 1.0 / (N + 1);
  const double d = 1.0 / (h * h);
  Triplets t;
  auto id = [N](int i, int j) { return i + N * j; };
  for (int j = 0; j < N; ++j) {
    for (int i = 0; i < N; ++i) {
      t.emplace_back(id(i, j), id(i, j), -4.0 * d);
      if (i > 0) t.emplace_back(id(i, j), id(i - 1, j), d + vx / (2 * h));
      if (i < N - 1) t.emplace_back(id(i, j), id(i + 1, j), d - vx / (2 * h));
      if (j > 0) t.emplace_back(id(i, j), id(i, j - 1), d + vy / (2 * h));
      if (j < N - 1) t.emplace_back(id(i, j), id(i, j + 1), d - vy / (2 * h));
    }
  }
  return FromTriplets(N * N, t);
}

// 2-D linear finite-element-like mass matrix (symmetric positive definite): kron of
// tridiag(1, 4, 1)/6 with itself.
SparseMatrix Mass(int N) {
  Triplets t;
  auto id = [N](int i, int j) { return i + N * j; };
  auto w = [](int a, int b) { return a == b ? 4.0 / 6.0 : 1.0 / 6.0; };
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int i2 = i + di, j2 = j + dj;
          if (i2 < 0 || i2 >= N || j2 < 0 || j2 >= N) continue;
          t.emplace_back(id(i, j), id(i2, j2), w(i, i2) * w(j, j2));
        }
  return FromTriplets(N * N, t);
}

Matrix DenseSolve(EquationKind kind, const Matrix& A, const Matrix& Q, const Matrix* E) {
  LyapunovOptions o;
  o.method = LyapunovMethod::kBartelsStewart;
  o.refinement_steps = 0;  // double-double refinement is slow at n = 371 and not needed here
  o.estimate_condition = 0;
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kind, A, Q, &P, o, E);
  EXPECT_EQ(s.status, Status::kSuccess) << s.message;
  return P;
}

double RelDiff(const Matrix& X, const Matrix& Y) { return (X - Y).norm() / Y.norm(); }

// Dense residual of the original equation, independent of the library's low-rank formula.
double DenseResidualNorm(EquationKind kind, const Matrix& A, const Matrix& Q, const Matrix& X,
                         const Matrix& E) {
  if (kind == EquationKind::kContinuous)
    return (A * X * E.transpose() + E * X * A.transpose() + Q).norm();
  return (A * X * A.transpose() - E * X * E.transpose() + Q).norm();
}

LowRankOptions Strict() {
  LowRankOptions o;
  o.contract_residual = false;  // ||R|| / ||B'B||: much stricter than the contract measure
  o.tolerance = 1e-12;
  return o;
}

struct Rail {
  SparseMatrix A, E;
  Matrix B;
};

const Rail& Rail371() {
  static const Rail rail = [] {
    const std::string dir = std::string(COVPROP_TEST_DATA_DIR) + "/rail371/";
    Rail r;
    r.A = ReadMatrixMarketSparse(dir + "rail_371_A.mtx");
    r.E = ReadMatrixMarketSparse(dir + "rail_371_E.mtx");
    r.B = ReadMatrixMarket(dir + "rail_371_B.mtx");
    return r;
  }();
  return rail;
}

// Rail 371 (E given) solved with two option sets, both required to succeed.
struct RailPair {
  Matrix Z[2];
  LowRankSummary s[2];
};
void SolveRail371Pair(const LowRankOptions& first, const LowRankOptions& second, RailPair* out) {
  const Rail& r = Rail371();
  const LowRankOptions* options[2] = {&first, &second};
  for (int k = 0; k < 2; ++k) {
    out->s[k] = SolveLowRankLyapunov(EquationKind::kContinuous, r.A, r.B, &out->Z[k],
                                     *options[k], &r.E);
    ASSERT_EQ(out->s[k].status, Status::kSuccess) << out->s[k].FullReport();
  }
}

bool HasComplexShift(const LowRankSummary& s) {
  for (const auto& p : s.shifts)
    if (p.imag() != 0.0) return true;
  return false;
}

TEST(LowRank, ConvectionDiffusionMatchesDenseWithComplexShifts) {
  const SparseMatrix A = ConvectionDiffusion(10, 60.0, 35.0);  // complex spectrum
  const Matrix B = test::RandomNormal(A.rows(), 2, 7);
  for (ShiftStrategy strategy : {ShiftStrategy::kPenzl, ShiftStrategy::kProjection}) {
    LowRankOptions o = Strict();
    o.shift_strategy = strategy;
    Matrix Z;
    const LowRankSummary s = SolveLowRankLyapunov(EquationKind::kContinuous, A, B, &Z, o);
    ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
    EXPECT_TRUE(HasComplexShift(s)) << ToString(strategy) << "\n" << s.FullReport();
    EXPECT_EQ(s.factorization, "umfpack");
    const Matrix Ad(A);
    const Matrix Q = B * B.transpose();
    const Matrix P = DenseSolve(EquationKind::kContinuous, Ad, Q, nullptr);
    const Matrix X = Z * Z.transpose();
    EXPECT_LT(RelDiff(X, P), 1e-9) << ToString(strategy);
    const Matrix I = Matrix::Identity(A.rows(), A.rows());
    const double r = DenseResidualNorm(EquationKind::kContinuous, Ad, Q, X, I) / Q.norm();
    EXPECT_LT(r, 1e-11) << ToString(strategy);
    EXPECT_TRUE(s.exact_residual);
    EXPECT_NEAR(s.rhs_relative_residual, r, 1e-3 * r + 1e-15);
    EXPECT_EQ(static_cast<int>(s.residual_history.size()), static_cast<int>(s.shifts.size()));
    EXPECT_LE(s.residual_history.back(), o.tolerance);
  }
}

TEST(LowRank, RealAndComplexShiftsGiveTheSameSolution) {
  const SparseMatrix A = ConvectionDiffusion(8, 40.0, 0.0);
  const Matrix B = test::RandomNormal(A.rows(), 1, 3);
  const Matrix P = DenseSolve(EquationKind::kContinuous, Matrix(A), B * B.transpose(), nullptr);
  // Only real shifts, then only complex pairs: both converge to the same X.
  LowRankOptions real = Strict(), cplx = Strict();
  real.shifts = {-30.0, -150.0, -700.0, -1500.0};
  cplx.shifts = {{-30.0, 20.0}, {-150.0, 100.0}, {-700.0, 200.0}, {-1500.0, 300.0}};
  Matrix Zr, Zc;
  const LowRankSummary sr = SolveLowRankLyapunov(EquationKind::kContinuous, A, B, &Zr, real);
  const LowRankSummary sc = SolveLowRankLyapunov(EquationKind::kContinuous, A, B, &Zc, cplx);
  ASSERT_EQ(sr.status, Status::kSuccess) << sr.FullReport();
  ASSERT_EQ(sc.status, Status::kSuccess) << sc.FullReport();
  EXPECT_FALSE(HasComplexShift(sr));
  EXPECT_TRUE(HasComplexShift(sc));
  EXPECT_LT(RelDiff(Zr * Zr.transpose(), P), 1e-9);
  EXPECT_LT(RelDiff(Zc * Zc.transpose(), P), 1e-9);
  // Z stays real with complex shifts by construction (Matrix is real); its width is even per
  // pair before compression.
  EXPECT_EQ(sc.columns_before_compression % 2, 0);
}

TEST(LowRank, Rail371GeneralizedMatchesDense) {
  const Rail& r = Rail371();
  ASSERT_EQ(r.A.rows(), 371);
  const Matrix Ad(r.A), Ed(r.E);
  const Matrix Q = r.B * r.B.transpose();
  const Matrix P = DenseSolve(EquationKind::kContinuous, Ad, Q, &Ed);
  // Penzl only: projection shifts converge slowly on the rail (hundreds of steps, each with
  // its own factorization); they are tested on the convection-diffusion problems.
  for (ShiftStrategy strategy : {ShiftStrategy::kPenzl}) {
    LowRankOptions o = Strict();
    o.shift_strategy = strategy;
    Matrix Z;
    const LowRankSummary s =
        SolveLowRankLyapunov(EquationKind::kContinuous, r.A, r.B, &Z, o, &r.E);
    ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
    EXPECT_TRUE(s.symmetric);
    EXPECT_EQ(s.factorization, "cholmod");
    EXPECT_FALSE(HasComplexShift(s));
    const Matrix X = Z * Z.transpose();
    EXPECT_LT(RelDiff(X, P), 1e-8) << ToString(strategy);
    // A dense residual in double cannot resolve much below eps ||A|| ||X|| ||E|| / ||Q||.
    EXPECT_LT(DenseResidualNorm(EquationKind::kContinuous, Ad, Q, X, Ed) / Q.norm(), 1e-10);
    EXPECT_LT(s.rank, 371);

  }
}

TEST(LowRank, Rail371DefaultsMeetTheContractResidual) {
  const Rail& r = Rail371();
  Matrix Z;
  LowRankOptions o;
  o.contract_residual = true;  // stop on the contract measure itself
  const LowRankSummary s = SolveLowRankLyapunov(EquationKind::kContinuous, r.A, r.B, &Z, o, &r.E);
  ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
  // The default measure ||R|| / ||B'B|| is stricter: more iterations, still <= 1e-10.
  Matrix Zd;
  const LowRankSummary sd =
      SolveLowRankLyapunov(EquationKind::kContinuous, r.A, r.B, &Zd, {}, &r.E);
  ASSERT_EQ(sd.status, Status::kSuccess) << sd.FullReport();
  EXPECT_LE(sd.rhs_relative_residual, 1e-10);
  EXPECT_GT(sd.iterations, s.iterations);
  const Matrix Ad(r.A), Ed(r.E), Q = r.B * r.B.transpose();
  // Contract relative residual computed densely here.
  const Matrix X = Z * Z.transpose();
  const double contract = DenseResidualNorm(EquationKind::kContinuous, Ad, Q, X, Ed) /
                          (2 * Ad.norm() * Ed.norm() * X.norm() + Q.norm());
  EXPECT_LE(contract, 1e-10);
  EXPECT_NEAR(s.relative_residual, contract, 1e-3 * contract + 1e-17);
  EXPECT_EQ(s.rank, Z.cols());
  EXPECT_FALSE(s.BriefReport().empty());
  EXPECT_NE(s.FullReport().find("residual history"), std::string::npos);
}

TEST(LowRank, GeneralizedNonsymmetricUsesLu) {
  const int N = 9;
  const SparseMatrix A = ConvectionDiffusion(N, 50.0, 10.0);
  const SparseMatrix E = Mass(N);
  const Matrix B = test::RandomNormal(A.rows(), 3, 11);
  Matrix Z;
  const LowRankSummary s =
      SolveLowRankLyapunov(EquationKind::kContinuous, A, B, &Z, Strict(), &E);
  ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
  EXPECT_FALSE(s.symmetric);
  const Matrix Ad(A), Ed(E), Q = B * B.transpose();
  const Matrix P = DenseSolve(EquationKind::kContinuous, Ad, Q, &Ed);
  EXPECT_LT(RelDiff(Z * Z.transpose(), P), 1e-9);
}

TEST(LowRank, DiscreteViaCayleyMatchesDense) {
  const int N = 8;
  const SparseMatrix Ac = ConvectionDiffusion(N, 20.0, 5.0);
  SparseMatrix I(N * N, N * N);
  I.setIdentity();
  const SparseMatrix A = SparseMatrix(I + 0.9e-3 * Ac);  // a stable explicit Euler step
  const Matrix B = test::RandomNormal(A.rows(), 2, 5);
  const Matrix Ad(A), Q = B * B.transpose();
  const Matrix Id = Matrix::Identity(A.rows(), A.rows());
  {
    Matrix Z;
    const LowRankSummary s = SolveLowRankLyapunov(EquationKind::kDiscrete, A, B, &Z, Strict());
    ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
    const Matrix P = DenseSolve(EquationKind::kDiscrete, Ad, Q, nullptr);
    EXPECT_LT(RelDiff(Z * Z.transpose(), P), 1e-9);
    EXPECT_LT(DenseResidualNorm(EquationKind::kDiscrete, Ad, Q, Z * Z.transpose(), Id) / Q.norm(),
              1e-11);
  }
  {  // generalized A X A' - E X E' + B B' = 0
    const SparseMatrix E = SparseMatrix(I + 0.05 * Mass(N));
    const Matrix Ed(E);
    Matrix Z;
    const LowRankSummary s =
        SolveLowRankLyapunov(EquationKind::kDiscrete, A, B, &Z, Strict(), &E);
    ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
    const Matrix P = DenseSolve(EquationKind::kDiscrete, Ad, Q, &Ed);
    EXPECT_LT(RelDiff(Z * Z.transpose(), P), 1e-9);
  }
}

TEST(LowRank, CompressionKeepsTheResidual) {
  const Rail& r = Rail371();
  LowRankOptions plain = Strict(), compressed = Strict();
  plain.compress = false;
  RailPair run;
  ASSERT_NO_FATAL_FAILURE(SolveRail371Pair(plain, compressed, &run));
  const Matrix &Zp = run.Z[0], &Zc = run.Z[1];
  const LowRankSummary &sp = run.s[0], &sc = run.s[1];
  EXPECT_EQ(sp.rank, sp.columns_before_compression);
  EXPECT_LT(sc.rank, sp.rank);  // the ADI columns are far from independent
  // The ADI estimate met 1e-12; the exact residual has a rounding floor of a few 1e-12 here.
  EXPECT_LE(sc.rhs_relative_residual, 1e-11);
  EXPECT_LE(sc.rhs_relative_residual, 2 * sp.rhs_relative_residual + 1e-12);
  // Default (contract) tolerance: compression keeps the contract residual below it.
  Matrix Zd;
  const LowRankSummary sd =
      SolveLowRankLyapunov(EquationKind::kContinuous, r.A, r.B, &Zd, {}, &r.E);
  ASSERT_EQ(sd.status, Status::kSuccess);
  EXPECT_LT(sd.rank, sd.columns_before_compression);
  EXPECT_LE(sd.relative_residual, 1e-10);
  EXPECT_LE(LowRankRelativeResidual(EquationKind::kContinuous, r.A, r.B, Zd, &r.E), 1e-10);

  EXPECT_LT(RelDiff(Zc * Zc.transpose(), Zp * Zp.transpose()), 1e-11);
  // Compressed columns are mutually orthogonal (Z <- Z V).
  const Matrix G = Zc.transpose() * Zc;
  const Matrix off = G - Matrix(G.diagonal().asDiagonal());
  EXPECT_LT(off.norm(), 1e-10 * G.norm());
}

// The residual-factor form: after every step R_k = W_k W_k^T exactly, so the ADI measure
// ||W^T W||_F / ||B^T B||_F the loop stops on must be the true residual of the (uncompressed)
// Z it returns. Checked against an independent dense residual of Z Z^T at a loose tolerance,
// where the residual (~1e-4 ||B B^T||) is far above the dense rounding floor, on the CHOLMOD
// path with real shifts (rail 371, E given) and on the UMFPACK path with complex pairs.
TEST(LowRank, ResidualFactorNormIsTheExactResidual) {
  struct Case {
    const char* name;
    SparseMatrix A, E;
    bool has_e;
    Matrix B;
  };
  std::vector<Case> cases;
  cases.push_back({"rail371", Rail371().A, Rail371().E, true, Rail371().B});
  cases.push_back({"convection-diffusion", ConvectionDiffusion(10, 60.0, 35.0), SparseMatrix(),
                   false, test::RandomNormal(100, 2, 31)});
  for (const Case& c : cases) {
    LowRankOptions o;
    o.tolerance = 1e-3;  // the dense floor is ~4e-17 ||B B^T||: 1e-12 relative needs R >> 1e-5
    o.compress = false;  // the ADI measure is the residual of the uncompressed factor
    o.residual_identity = false;  // the QR of [A Z, E Z, B], not W W^T itself
    Matrix Z;
    const LowRankSummary s = SolveLowRankLyapunov(EquationKind::kContinuous, c.A, c.B, &Z, o,
                                                  c.has_e ? &c.E : nullptr);
    ASSERT_EQ(s.status, Status::kSuccess) << c.name << "\n" << s.FullReport();
    EXPECT_EQ(s.rank, s.columns_before_compression);
    const Matrix Ad(c.A);
    const Matrix Ed = c.has_e ? Matrix(c.E) : Matrix(Matrix::Identity(c.A.rows(), c.A.rows()));
    const Matrix Q = c.B * c.B.transpose();
    const double dense =
        DenseResidualNorm(EquationKind::kContinuous, Ad, Q, Z * Z.transpose(), Ed) / Q.norm();
    const double adi = s.residual_history.back();
    EXPECT_GT(dense, 1e-9) << c.name;  // far above the rounding floor
    // The exact low-rank residual of the returned Z (QR of [A Z, E Z, B], what the report
    // prints) equals the residual-factor norm the iteration used, to 1e-12.
    EXPECT_TRUE(s.exact_residual);
    EXPECT_NEAR(adi, s.rhs_relative_residual, 1e-12 * s.rhs_relative_residual) << c.name;
    // And both agree with the dense n x n residual, whose own rounding (products of norms
    // ||A|| ||X|| ||E|| about 1e5 ||B B^T|| on the rail) limits the comparison to ~1e-11.
    EXPECT_NEAR(adi, dense, 1e-10 * dense) << c.name;
  }
}

// The identity route of the exact residual (docs/low-rank-adi.md#exact-residual): for a
// continuous equation iterated with real shifts, ||W W^T - (A D (E D)^T + E D (A D)^T)||_F
// (D the dropped directions) must equal the QR route's residual of the same returned Z, and
// both the dense n x n residual where that is accurate (a loose tolerance: R far above the
// dense rounding floor); complex shifts and discrete equations keep the QR route.
TEST(LowRank, IdentityResidualAgreesWithTheQrRouteAndTheDenseResidual) {
  const Rail& r = Rail371();
  const Matrix Ad(r.A), Ed(r.E), Q = r.B * r.B.transpose();
  int compressed_identity_runs = 0;  // dropped directions D not empty
  for (double tol : {1e-10, 1e-3}) {
    for (bool compress : {true, false}) {
      LowRankOptions id, qr;
      id.tolerance = qr.tolerance = tol;
      id.compress = qr.compress = compress;
      qr.residual_identity = false;
      RailPair run;
      ASSERT_NO_FATAL_FAILURE(SolveRail371Pair(id, qr, &run));
      const Matrix &Zi = run.Z[0], &Zq = run.Z[1];
      const LowRankSummary &si = run.s[0], &sq = run.s[1];
      const std::string what = "tol " + std::to_string(tol) + (compress ? " compressed" : "");
      EXPECT_FALSE(sq.residual_by_identity) << what;
      EXPECT_TRUE(si.exact_residual && sq.exact_residual) << what;
      EXPECT_EQ(Zi, Zq) << what;  // the route changes the report, not the factor
      // The identity route when it takes fewer flops (LowRankOptions::residual_identity): here
      // every run (at 1e-10 compressed: 259 ADI columns, 132 kept).
      const double m = 7, c = si.columns_before_compression, k = si.rank, d = c - k;
      const bool cheaper = 0.5 * (m + 2 * d) * (m + 2 * d) + c * d < (2 * k + m) * (2 * k + m);
      EXPECT_TRUE(cheaper) << what;
      EXPECT_EQ(si.residual_by_identity, cheaper) << what << "\n" << si.FullReport();
      if (!cheaper) continue;
      if (compress) {
        EXPECT_LT(si.rank, si.columns_before_compression) << what;
        ++compressed_identity_runs;
      }
      EXPECT_NEAR(si.rhs_relative_residual, sq.rhs_relative_residual,
                  1e-4 * sq.rhs_relative_residual) << what;
      EXPECT_NEAR(si.relative_residual, sq.relative_residual, 1e-4 * sq.relative_residual)
          << what;
      EXPECT_NE(si.FullReport().find("by the ADI identity"), std::string::npos) << what;
      if (tol == 1e-3) {
        const double dense =
            DenseResidualNorm(EquationKind::kContinuous, Ad, Q, Zi * Zi.transpose(), Ed) /
            Q.norm();
        EXPECT_GT(dense, 1e-9) << what;
        EXPECT_NEAR(si.rhs_relative_residual, dense, 1e-8 * dense) << what;
      }
    }
  }
  EXPECT_EQ(compressed_identity_runs, 2);
  // Complex shift pairs (a non-symmetric pencil) and the discrete equation: the QR route.
  const SparseMatrix C = ConvectionDiffusion(10, 60.0, 35.0);
  const Matrix B = test::RandomNormal(C.rows(), 2, 7);
  Matrix Z;
  const LowRankSummary sc = SolveLowRankLyapunov(EquationKind::kContinuous, C, B, &Z, {});
  ASSERT_EQ(sc.status, Status::kSuccess) << sc.FullReport();
  ASSERT_TRUE(HasComplexShift(sc));
  EXPECT_FALSE(sc.residual_by_identity);
  EXPECT_TRUE(sc.exact_residual);
  SparseMatrix I(64, 64);
  I.setIdentity();
  const SparseMatrix Ad2 = SparseMatrix(I + 0.9e-3 * ConvectionDiffusion(8, 0.0, 0.0));
  const Matrix Bd = test::RandomNormal(64, 2, 9);
  const LowRankSummary sd = SolveLowRankLyapunov(EquationKind::kDiscrete, Ad2, Bd, &Z, {});
  ASSERT_EQ(sd.status, Status::kSuccess) << sd.FullReport();
  EXPECT_FALSE(sd.residual_by_identity);
  EXPECT_TRUE(sd.exact_residual);
}

// Z is kept in column chunks (126 columns for m = 7); a run much wider than one chunk must give
// the same X compressed and uncompressed, and the compressed rank must not exceed the
// uncompressed one while the exact residual stays below the tolerance.
TEST(LowRank, FactorSpanningSeveralChunksCompressesCorrectly) {
  const Rail& r = Rail371();
  LowRankOptions plain = Strict(), compressed = Strict();
  plain.compress = false;
  plain.exact_residual = compressed.exact_residual = true;
  RailPair run;
  ASSERT_NO_FATAL_FAILURE(SolveRail371Pair(plain, compressed, &run));
  const Matrix &Zp = run.Z[0], &Zc = run.Z[1];
  const LowRankSummary &sp = run.s[0], &sc = run.s[1];
  ASSERT_GT(sp.columns_before_compression, 2 * 126);
  EXPECT_EQ(Zp.cols(), sp.columns_before_compression);
  const Matrix Q = r.B * r.B.transpose();
  const Matrix Ed(r.E);
  const Matrix P = DenseSolve(EquationKind::kContinuous, Matrix(r.A), Q, &Ed);
  EXPECT_LT(RelDiff(Zp * Zp.transpose(), P), 1e-8);
  EXPECT_LT(RelDiff(Zc * Zc.transpose(), Zp * Zp.transpose()), 1e-10);
  EXPECT_LE(sc.rank, sp.rank);
  EXPECT_LE(sc.rhs_relative_residual, 1e-11);  // tolerance 1e-12 plus the rounding floor
}

TEST(LowRank, ResidualFormulaMatchesDense) {
  const int N = 6;
  const SparseMatrix A = ConvectionDiffusion(N, 10.0, 3.0), E = Mass(N);
  const Matrix B = test::RandomNormal(A.rows(), 2, 21), Z = test::RandomNormal(A.rows(), 5, 22);
  const Matrix Ad(A), Ed(E), Q = B * B.transpose(), X = Z * Z.transpose();
  const Matrix Id = Matrix::Identity(A.rows(), A.rows());
  for (EquationKind kind : {EquationKind::kContinuous, EquationKind::kDiscrete}) {
    const double dense = DenseResidualNorm(kind, Ad, Q, X, Ed);
    EXPECT_NEAR(LowRankResidualNorm(kind, A, B, Z, &E), dense, 1e-12 * dense);
    const double dense_i = DenseResidualNorm(kind, Ad, Q, X, Id);
    EXPECT_NEAR(LowRankResidualNorm(kind, A, B, Z, nullptr), dense_i, 1e-12 * dense_i);
  }
  // Contract relative residual agrees with the dense solver library's definition.
  const double rel = LowRankRelativeResidual(EquationKind::kContinuous, A, B, Z, &E);
  EXPECT_NEAR(rel, RelativeResidual(EquationKind::kContinuous, Ad, Q, X, &Ed), 1e-12 * rel);
  const double reld = LowRankRelativeResidual(EquationKind::kDiscrete, A, B, Z, nullptr);
  EXPECT_NEAR(reld, RelativeResidual(EquationKind::kDiscrete, Ad, Q, X, nullptr), 1e-12 * reld);
}

TEST(LowRank, UnstablePencilIsReported) {
  const SparseMatrix A = -ConvectionDiffusion(6, 0.0, 0.0);  // symmetric positive definite
  const Matrix B = test::RandomNormal(A.rows(), 1, 1);
  for (ShiftStrategy strategy : {ShiftStrategy::kPenzl, ShiftStrategy::kProjection}) {
    LowRankOptions o;
    o.shift_strategy = strategy;
    Matrix Z;
    const LowRankSummary s = SolveLowRankLyapunov(EquationKind::kContinuous, A, B, &Z, o);
    EXPECT_EQ(s.status, Status::kUnstable) << ToString(strategy);
    EXPECT_NE(s.message.find("not stable"), std::string::npos) << s.message;
    EXPECT_EQ(Z.size(), 0);
  }
  // Discrete: spectral radius > 1.
  SparseMatrix I(10, 10);
  I.setIdentity();
  const SparseMatrix Ad = SparseMatrix(1.5 * I);
  Matrix Z;
  const LowRankSummary s =
      SolveLowRankLyapunov(EquationKind::kDiscrete, Ad, test::RandomNormal(10, 1, 2), &Z);
  EXPECT_EQ(s.status, Status::kUnstable) << s.FullReport();
  EXPECT_NE(s.message.find("modulus >= 1"), std::string::npos) << s.message;
}

TEST(LowRank, SingularEAndSingularAAreReported) {
  const SparseMatrix A = ConvectionDiffusion(5, 0.0, 0.0);
  const Matrix B = test::RandomNormal(A.rows(), 1, 4);
  Triplets t;
  for (int i = 1; i < A.rows(); ++i) t.emplace_back(i, i, 1.0);  // E(0,0) = 0
  const SparseMatrix E = FromTriplets(A.rows(), t);
  Matrix Z;
  LowRankSummary s = SolveLowRankLyapunov(EquationKind::kContinuous, A, B, &Z, {}, &E);
  EXPECT_EQ(s.status, Status::kSingular) << s.FullReport();
  EXPECT_NE(s.message.find("E"), std::string::npos);
  // A with a zero row and column: eigenvalue 0, no unique solution.
  Triplets ta;
  for (int j = 0; j < A.outerSize(); ++j)
    for (SparseMatrix::InnerIterator it(A, j); it; ++it)
      if (it.row() != 0 && it.col() != 0) ta.emplace_back(it.row(), it.col(), it.value());
  const SparseMatrix As = FromTriplets(A.rows(), ta);
  s = SolveLowRankLyapunov(EquationKind::kContinuous, As, B, &Z);
  EXPECT_EQ(s.status, Status::kNoUniqueSolution) << s.FullReport();
}

TEST(LowRank, ShiftOnAnEigenvalueIsNudgedOrReported) {
  // A + p I is singular for p = -1 when A has the (unstable) eigenvalue 1.
  Triplets t = {{0, 0, 1.0}, {1, 1, -2.0}, {2, 2, -3.0}};
  const SparseMatrix A = FromTriplets(3, t);
  const Matrix B = Matrix::Ones(3, 1);
  LowRankOptions o;
  o.shifts = {-1.0};
  o.max_iterations = 20;
  Matrix Z;
  LowRankSummary s = SolveLowRankLyapunov(EquationKind::kContinuous, A, B, &Z, o);
  bool nudged = false;
  for (const auto& w : s.warnings) nudged = nudged || w.find("singular") != std::string::npos;
  EXPECT_TRUE(nudged) << s.FullReport();
  EXPECT_NE(s.status, Status::kSuccess);  // the unstable mode makes ADI diverge
  // Two eigenvalues at the shift and at the nudged shift: nothing helps.
  t = {{0, 0, 1.0}, {1, 1, 1.0 + 1e-6}, {2, 2, -3.0}};
  s = SolveLowRankLyapunov(EquationKind::kContinuous, FromTriplets(3, t), B, &Z, o);
  EXPECT_EQ(s.status, Status::kSingular) << s.FullReport();
  EXPECT_NE(s.message.find("hits an eigenvalue"), std::string::npos);
}

TEST(LowRank, IterationCapGivesNotConverged) {
  const Rail& r = Rail371();
  LowRankOptions o;
  o.max_iterations = 2;
  Matrix Z;
  const LowRankSummary s = SolveLowRankLyapunov(EquationKind::kContinuous, r.A, r.B, &Z, o, &r.E);
  EXPECT_EQ(s.status, Status::kNotConverged);
  EXPECT_EQ(s.iterations, 2);
  EXPECT_EQ(Z.size(), 0);
}

// A problem ADI cannot finish: one given shift far from A's spectrum (eigenvalues of the
// 10 x 10 grid Laplacian in about [-970, -20]) contracts the residual by about 1 - 1e-7 per step.
LowRankOptions Endless() {
  LowRankOptions o;
  o.shifts = {{-1e-6, 0.0}};
  o.max_iterations = 400000;
  o.compress = false;
  o.exact_residual = false;
  return o;
}

TEST(LowRank, CancelledTokenStopsBeforeTheFirstIteration) {
  const SparseMatrix A = ConvectionDiffusion(10, 0.0, 0.0);
  LowRankOptions o = Endless();
  o.cancel = CancellationToken::Create();
  o.cancel.Cancel();
  Matrix Z;
  const LowRankSummary s =
      SolveLowRankLyapunov(EquationKind::kContinuous, A, Matrix::Ones(100, 1), &Z, o);
  EXPECT_EQ(s.status, Status::kCancelled) << s.FullReport();
  EXPECT_LE(s.iterations, 1);
  EXPECT_EQ(Z.size(), 0);
  EXPECT_NE(s.message.find("cancelled"), std::string::npos);
  // The process-wide request (the CLI's SIGINT handler) is seen the same way.
  o.cancel = {};
  RequestCancellation();
  const LowRankSummary g =
      SolveLowRankLyapunov(EquationKind::kContinuous, A, Matrix::Ones(100, 1), &Z, o);
  ResetCancellation();
  EXPECT_EQ(g.status, Status::kCancelled);
  EXPECT_LE(g.iterations, 1);
}

TEST(LowRank, TokenCancelledFromAnotherThreadStopsTheIteration) {
  const SparseMatrix A = ConvectionDiffusion(10, 0.0, 0.0);
  LowRankOptions o = Endless();
  o.cancel = CancellationToken::Create();
  std::thread canceller([token = o.cancel] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    token.Cancel();
  });
  Matrix Z;
  const LowRankSummary s =
      SolveLowRankLyapunov(EquationKind::kContinuous, A, Matrix::Ones(100, 1), &Z, o);
  canceller.join();
  EXPECT_EQ(s.status, Status::kCancelled) << s.BriefReport();
  EXPECT_GT(s.iterations, 0);  // it was iterating when the token was cancelled
  EXPECT_LT(s.iterations, o.max_iterations);
  EXPECT_EQ(s.residual_history.size(), static_cast<size_t>(s.iterations));
  EXPECT_EQ(Z.size(), 0);
}

TEST(LowRank, BadInputThrows) {
  const SparseMatrix A = ConvectionDiffusion(4, 0.0, 0.0);
  Matrix Z;
  EXPECT_THROW(SolveLowRankLyapunov(EquationKind::kContinuous, A, Matrix::Ones(5, 1), &Z),
               std::invalid_argument);
  EXPECT_THROW(SolveLowRankLyapunov(EquationKind::kContinuous, A, Matrix::Ones(16, 0), &Z),
               std::invalid_argument);
  const SparseMatrix E = ConvectionDiffusion(3, 0.0, 0.0);
  EXPECT_THROW(SolveLowRankLyapunov(EquationKind::kContinuous, A, Matrix::Ones(16, 1), &Z, {}, &E),
               std::invalid_argument);
  Matrix Bn = Matrix::Ones(16, 1);
  Bn(3, 0) = std::nan("");
  EXPECT_THROW(SolveLowRankLyapunov(EquationKind::kContinuous, A, Bn, &Z), std::invalid_argument);
  SparseMatrix rect(4, 5);
  EXPECT_THROW(SolveLowRankLyapunov(EquationKind::kContinuous, rect, Matrix::Ones(4, 1), &Z),
               std::invalid_argument);
  LowRankOptions o;
  o.tolerance = 0.0;
  EXPECT_THROW(SolveLowRankLyapunov(EquationKind::kContinuous, A, Matrix::Ones(16, 1), &Z, o),
               std::invalid_argument);
  o = {};
  o.shifts = {{1.0, 0.0}};
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("Re < 0"), std::string::npos);
  // B = 0: X = 0 exactly, rank 0.
  const LowRankSummary s =
      SolveLowRankLyapunov(EquationKind::kContinuous, A, Matrix::Zero(16, 2), &Z);
  EXPECT_EQ(s.status, Status::kSuccess);
  EXPECT_EQ(Z.cols(), 0);
}

}  // namespace
}  // namespace covprop
