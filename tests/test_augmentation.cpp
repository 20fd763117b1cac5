// Tests of process-noise (eq. 4.81) and measurement-noise (eq. 4.87) augmentation against
// matrices written out by hand, the seed's Problems 4.23, 4.25, 4.29 and 4.30 against closed
// forms derived here (the derivations are in the comments), composition helpers, the GNSS
// clock model and the validation errors.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/models/augmentation.hpp"
#include "covprop/solvers/discretization.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using test::RandomNormal;

constexpr double kPi = 3.14159265358979323846;

LinearModel Model(const std::string& block, std::vector<std::string> states, Matrix F, Matrix G,
                  Matrix Qc, std::vector<std::string> noises, Matrix H, Matrix R,
                  std::vector<std::string> outputs) {
  LinearModel m;
  m.states.AddBlock(block, states);
  m.F = std::move(F);
  m.G = std::move(G);
  m.Qc = std::move(Qc);
  m.noise_names = std::move(noises);
  m.H = std::move(H);
  m.R = std::move(R);
  m.output_names = std::move(outputs);
  m.Validate();
  return m;
}

Matrix M(std::initializer_list<std::initializer_list<double>> rows) {
  Matrix m(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(rows.begin()->size()));
  Eigen::Index i = 0;
  for (const auto& r : rows) {
    Eigen::Index j = 0;
    for (double v : r) m(i, j++) = v;
    ++i;
  }
  return m;
}

// A second-order system with two white noises and one output.
LinearModel Oscillator() {
  return Model("sys", {"p", "v"}, M({{0, 1}, {-4, -0.4}}), M({{0, 1}, {1, 0}}),
               M({{0.5, 0}, {0, 0.2}}), {"w", "u"}, M({{1, 0}}), M({{0.01}}), {"z"});
}

// First-order Gauss–Markov shaping filter with output gain c and output white part r.
LinearModel GaussMarkovFilter(double beta, double sigma, double c, double r) {
  return Model("sf", {"x"}, M({{-beta}}), M({{1}}), M({{2 * sigma * sigma * beta}}), {"sf.w"},
               M({{c}}), M({{r}}), {"sf.y"});
}

TEST(Augmentation, ColouredProcessNoiseByHand) {
  const LinearModel aug =
      AugmentColouredProcessNoise(Oscillator(), {"w"}, GaussMarkovFilter(0.5, 2.0, 3.0, 0.0), "cn");
  EXPECT_EQ(aug.F, M({{0, 1, 0}, {-4, -0.4, 3}, {0, 0, -0.5}}));
  EXPECT_EQ(aug.G, M({{1, 0}, {0, 0}, {0, 1}}));
  EXPECT_EQ(aug.Qc, M({{0.2, 0}, {0, 4.0}}));
  EXPECT_EQ(aug.H, M({{1, 0, 0}}));
  EXPECT_EQ(aug.R, M({{0.01}}));
  ASSERT_EQ(aug.noise_names.size(), 2u);
  EXPECT_EQ(aug.noise_names[0], "u");
  EXPECT_EQ(aug.noise_names[1], "cn.sf.w");
  EXPECT_EQ(aug.states.name(2), "cn.sf.x");
  EXPECT_EQ(aug.states.num_blocks(), 2);
  EXPECT_EQ(aug.output_names, std::vector<std::string>{"z"});
}

TEST(Augmentation, ProcessNoiseWithWhitePartByHand) {
  // G1 = [1; 2]: both states see the coloured noise; R_s = 0.3 gives a v_s column [1; 2; 0].
  const LinearModel aug =
      AugmentProcessNoise(Oscillator(), M({{1}, {2}}), GaussMarkovFilter(0.5, 2.0, 3.0, 0.3));
  EXPECT_EQ(aug.F, M({{0, 1, 3}, {-4, -0.4, 6}, {0, 0, -0.5}}));
  EXPECT_EQ(aug.G, M({{0, 1, 1, 0}, {1, 0, 2, 0}, {0, 0, 0, 1}}));
  Matrix Q = Matrix::Zero(4, 4);
  Q.diagonal() << 0.5, 0.2, 0.3, 4.0;
  EXPECT_EQ(aug.Qc, Q);
  EXPECT_EQ(aug.noise_names, (std::vector<std::string>{"w", "u", "sf.y", "sf.w"}));
}

TEST(Augmentation, MeasurementNoiseByHand) {
  LinearModel sys = Oscillator();
  sys.H = M({{1, 0}, {0, 1}});
  sys.R = M({{0.01, 0}, {0, 0.02}});
  sys.output_names = {"z1", "z2"};
  const LinearModel f = GaussMarkovFilter(1.0, 1.0, 2.0, 0.5);
  const LinearModel a = AugmentMeasurementNoise(sys, std::vector<std::string>{"z2"}, f);
  EXPECT_EQ(a.F, M({{0, 1, 0}, {-4, -0.4, 0}, {0, 0, -1}}));
  EXPECT_EQ(a.G, M({{0, 1, 0}, {1, 0, 0}, {0, 0, 1}}));
  EXPECT_EQ(a.Qc, M({{0.5, 0, 0}, {0, 0.2, 0}, {0, 0, 2}}));
  EXPECT_EQ(a.H, M({{1, 0, 0}, {0, 1, 2}}));
  EXPECT_EQ(a.R, M({{0.01, 0}, {0, 0.52}}));
  EXPECT_EQ(a.output_names, (std::vector<std::string>{"z1", "z2"}));
  // Explicit map: the filter output adds to both outputs, R gets E R_s E^T.
  const LinearModel b = AugmentMeasurementNoise(sys, M({{1}, {-1}}), f, "mn");
  EXPECT_EQ(b.H, M({{1, 0, 2}, {0, 1, -2}}));
  EXPECT_EQ(b.R, M({{0.51, -0.5}, {-0.5, 0.52}}));
  EXPECT_EQ(b.states.name(2), "mn.sf.x");
}

TEST(Augmentation, ErrorModelsCarryP0) {
  ErrorModel sys{Oscillator(), M({{1, 0.1}, {0.1, 2}})};
  ErrorModel f{GaussMarkovFilter(1.0, 1.0, 1.0, 0.0), M({{1}})};
  const ErrorModel a = AugmentColouredProcessNoise(sys, {"w"}, f);
  EXPECT_EQ(a.P0, M({{1, 0.1, 0}, {0.1, 2, 0}, {0, 0, 1}}));
  const ErrorModel s = Stack(sys, f, "extra");
  EXPECT_EQ(s.P0, a.P0);
  EXPECT_EQ(s.model.states.name(2), "extra.sf.x");
  ErrorModel bad = f;
  bad.P0 = Matrix::Zero(2, 2);
  EXPECT_THROW(AugmentColouredProcessNoise(sys, {"w"}, bad), std::invalid_argument);
}

TEST(Augmentation, Problem4_23ClosedForms) {
  // (a) F = [[-1, 0], [-1, 0]], G = [1; 1], Q = 1, P0 = I. Since x2' = x1', c = x2 - x1 is
  // constant (var 2, cov(x1(0), c) = -1); x1 is a unit-rate OU process:
  //   P11 = (1 + e^{-2t})/2, P12 = P11 - e^{-t}, P22 = P11 - 2 e^{-t} + 2,
  // so P(inf) = [[1/2, 1/2], [1/2, 5/2]] (it depends on P0: F is singular, no unique steady
  // state — the Lyapunov solver must not report one).
  const Matrix Fa = M({{-1, 0}, {-1, 0}}), Ga = M({{1}, {1}}), Q = M({{1}});
  // (b) F = -I, G = [5; 1]: P = e^{-2t} I + (1 - e^{-2t})/2 [[25, 5], [5, 1]].
  const Matrix Fb = M({{-1, 0}, {0, -1}}), Gb = M({{5}, {1}});
  const Matrix I = Matrix::Identity(2, 2);
  for (double t : {0.3, 2.0, 40.0}) {
    const double e1 = std::exp(-t), e2 = std::exp(-2 * t);
    const double p11 = 0.5 * (1 + e2);
    const Matrix Pa = M({{p11, p11 - e1}, {p11 - e1, p11 - 2 * e1 + 2}});
    const DiscretizationSummary da = Discretize(Fa, Ga, Q, t);
    const Matrix Pa_num = da.Phi * I * da.Phi.transpose() + da.Qd;
    EXPECT_LE((Pa_num - Pa).cwiseAbs().maxCoeff(), 1e-13) << t;
    const Matrix Pb = e2 * I + 0.5 * (1 - e2) * M({{25, 5}, {5, 1}});
    const DiscretizationSummary db = Discretize(Fb, Gb, Q, t);
    EXPECT_LE((db.Phi * db.Phi.transpose() + db.Qd - Pb).cwiseAbs().maxCoeff(), 1e-12) << t;
  }
  Matrix P;
  const LyapunovSummary sb = SolveLyapunov(EquationKind::kContinuous, Fb, Gb * Gb.transpose(), &P);
  ASSERT_EQ(sb.status, Status::kSuccess);
  EXPECT_LE((P - 0.5 * M({{25, 5}, {5, 1}})).cwiseAbs().maxCoeff(), 1e-13);
  const LyapunovSummary sa = SolveLyapunov(EquationKind::kContinuous, Fa, Ga * Ga.transpose(), &P);
  EXPECT_NE(sa.status, Status::kSuccess);  // eigenvalue 0: l_i + l_j = 0
}

TEST(Augmentation, Problem4_25ClosedForm) {
  // x_{k+1} = Phi x_k + [1; 1] w_k, Phi = [[0, 1/2], [-1/2, 2]], P0 = I. The eigenvalues
  // l = 1 +- sqrt(3)/2 (l^2 - 2 l + 1/4 = 0) with eigenvectors [1; 2 l]; with V of those,
  //   P_k = V (L^k M0 L^k + N o S_k) V^T, M0 = V^{-1} V^{-T}, N = V^{-1} g g^T V^{-T},
  //   S_k(a, b) = (1 - (l_a l_b)^k) / (1 - l_a l_b).
  // l_1 = 1.866 > 1: P_k grows without bound, no steady state.
  const Matrix Phi = M({{0, 0.5}, {-0.5, 2}}), g = M({{1}, {1}});
  const double l[2] = {1 + std::sqrt(3.0) / 2, 1 - std::sqrt(3.0) / 2};
  Matrix V(2, 2);
  V << 1, 1, 2 * l[0], 2 * l[1];
  const Matrix Vi = V.inverse();
  const Matrix M0 = Vi * Vi.transpose(), N = Vi * g * g.transpose() * Vi.transpose();
  Matrix P = Matrix::Identity(2, 2);
  for (int k = 1; k <= 12; ++k) {
    P = Phi * P * Phi.transpose() + g * g.transpose();
    Matrix D(2, 2);
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) {
        const double lab = l[a] * l[b];
        D(a, b) = std::pow(lab, k) * M0(a, b) + N(a, b) * (1 - std::pow(lab, k)) / (1 - lab);
      }
    const Matrix Pk = V * D * V.transpose();
    EXPECT_LE((P - Pk).cwiseAbs().maxCoeff(), 1e-12 * Pk.cwiseAbs().maxCoeff()) << k;
  }
  Matrix Pss;
  const LyapunovSummary s = SolveLyapunov(EquationKind::kDiscrete, Phi, g * g.transpose(), &Pss);
  EXPECT_FALSE(s.stable);
  EXPECT_FALSE(s.is_covariance);
}

TEST(Augmentation, Problem4_29ColouredDiscreteNoise) {
  // x_k = -2 x_{k-1} + w_{k-1}, E w_k w_j = e^{-|k-j|}. Shaping filter (corrected, Example 4.8;
  // docs/references.md#corrections):
  // w_k = r w_{k-1} + sqrt(1 - r^2) u_{k-1}, r = e^{-1}, unit variance. The augmented model has
  // the block form of eq. 4.81 (discrete: Phi in place of F): [[a, 1], [0, r]].
  // Closed form (a = -2, P0 = 1, c_k = cov(x_k, w_k), c_0 = 0):
  //   c_k = r (1 - (a r)^k) / (1 - a r),  P_k = a^2 P_{k-1} + 2 a c_{k-1} + 1, so
  //   P_k = a^{2k} + (1 + 2 a r/(1 - a r)) (a^{2k} - 1)/(a^2 - 1)
  //         - (2 a r/(1 - a r)) a^{2(k-1)} (1 - (r/a)^k)/(1 - r/a).
  // |a| > 1: no steady state (P_k ~ 4^k).
  const double a = -2.0, r = std::exp(-1.0);
  const LinearModel sys = Model("x", {"x"}, M({{a}}), M({{1}}), M({{1}}), {"w"}, Matrix::Zero(0, 1),
                                Matrix::Zero(0, 0), {});
  const LinearModel sf = Model("w", {"w"}, M({{r}}), M({{1}}), M({{1 - r * r}}), {"w.u"}, M({{1}}),
                               M({{0}}), {"w.out"});
  const LinearModel aug = AugmentColouredProcessNoise(sys, {"w"}, sf);
  ASSERT_EQ(aug.F, M({{a, 1}, {0, r}}));
  const Matrix Qd = aug.G * aug.Qc * aug.G.transpose();
  Matrix P = M({{1, 0}, {0, 1}});  // x0 independent of the stationary w
  for (int k = 1; k <= 15; ++k) {
    P = aug.F * P * aug.F.transpose() + Qd;
    const double ar = a * r, a2k = std::pow(a * a, k);
    const double pk =
        a2k + (1 + 2 * ar / (1 - ar)) * (a2k - 1) / (a * a - 1) -
        (2 * ar / (1 - ar)) * std::pow(a * a, k - 1) * (1 - std::pow(r / a, k)) / (1 - r / a);
    const double ck = r * (1 - std::pow(ar, k)) / (1 - ar);
    EXPECT_NEAR(P(0, 0), pk, 1e-12 * pk) << k;
    EXPECT_NEAR(P(0, 1), ck, 1e-13) << k;
    EXPECT_NEAR(P(1, 1), 1.0, 1e-14) << k;
  }
  Matrix Pss;
  EXPECT_FALSE(SolveLyapunov(EquationKind::kDiscrete, aug.F, Qd, &Pss).stable);
}

TEST(Augmentation, Problem4_30ColouredContinuousNoise) {
  // x' = -2 x + w, E w(t1) w(t2) = e^{-|t1 - t2|}: w is a Gauss–Markov process with beta = 1,
  // sigma = 1 (w' = -w + u, Qc = 2). With P0 = diag(1, 1) (stationary w independent of x0):
  //   c' = -3 c + 1 -> c = (1 - e^{-3t})/3;  P' = -4 P + 2 c ->
  //   P(t) = 1/6 - (2/3) e^{-3t} + (3/2) e^{-4t},  P(inf) = 1/6, c(inf) = 1/3.
  const LinearModel sys = Model("x", {"x"}, M({{-2}}), M({{1}}), M({{1}}), {"w"},
                                Matrix::Zero(0, 1), Matrix::Zero(0, 0), {});
  const ErrorModel aug =
      AugmentColouredProcessNoise(ErrorModel{sys, M({{1}})}, {"w"},
                                  ErrorModel{GaussMarkovFilter(1.0, 1.0, 1.0, 0.0), M({{1}})});
  ASSERT_EQ(aug.model.F, M({{-2, 1}, {0, -1}}));
  for (double t : {0.1, 0.8, 3.0, 20.0}) {
    const DiscretizationSummary d = Discretize(aug.model.F, aug.model.G, aug.model.Qc, t);
    const Matrix P = d.Phi * aug.P0 * d.Phi.transpose() + d.Qd;
    const double expected = 1.0 / 6 - 2.0 / 3 * std::exp(-3 * t) + 1.5 * std::exp(-4 * t);
    EXPECT_NEAR(P(0, 0), expected, 1e-14) << t;
    EXPECT_NEAR(P(0, 1), (1 - std::exp(-3 * t)) / 3, 1e-14) << t;
    EXPECT_NEAR(P(1, 1), 1.0, 1e-14) << t;
  }
  Matrix Pss;
  const LyapunovSummary s =
      SolveLyapunov(EquationKind::kContinuous, aug.model.F,
                    aug.model.G * aug.model.Qc * aug.model.G.transpose(), &Pss);
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_NEAR(Pss(0, 0), 1.0 / 6, 1e-15);
  EXPECT_NEAR(Pss(0, 1), 1.0 / 3, 1e-15);
  EXPECT_NEAR(Pss(1, 1), 1.0, 1e-15);
}

TEST(Augmentation, Couplings) {
  LinearModel m = Stack(Oscillator(), GaussMarkovFilter(1.0, 1.0, 1.0, 0.0), "b");
  AddCoupling(&m, "sys.v", "b.sf.x", 2.5);
  EXPECT_EQ(m.F(1, 2), 2.5);
  AddBlockCoupling(&m, "sys", "b.sf", M({{1}, {-1}}));
  EXPECT_EQ(m.F(0, 2), 1.0);
  EXPECT_EQ(m.F(1, 2), 1.5);
  EXPECT_THROW(AddCoupling(&m, "sys.q", "b.sf.x", 1.0), InputError);
  EXPECT_THROW(AddCoupling(&m, "sys.v", "b.sf.x", NAN), std::invalid_argument);
  EXPECT_THROW(AddBlockCoupling(&m, "nope", "b.sf", M({{1}})), InputError);
  EXPECT_THROW(AddBlockCoupling(&m, "sys", "b.sf", M({{1}})), std::invalid_argument);
  EXPECT_THROW(AddCoupling(nullptr, "sys.v", "b.sf.x", 1.0), std::invalid_argument);
}

TEST(Augmentation, GnssClockModel) {
  // Allan coefficients of a TCXO-like clock: q_b = c^2 h0/2, q_d = c^2 2 pi^2 h_-2.
  const double c = 299792458.0, h0 = 2e-19, hm2 = 2e-20;
  const GnssClockConfig cfg = GnssClockConfig::FromAllan(h0, hm2, 10.0, 1.0);
  EXPECT_DOUBLE_EQ(cfg.q_bias, c * c * h0 / 2);
  EXPECT_DOUBLE_EQ(cfg.q_drift, c * c * 2 * kPi * kPi * hm2);
  EXPECT_DOUBLE_EQ(GnssClockConfig::FromAllan(h0, hm2, 0, 0, 1.0).q_bias, h0 / 2);
  const ErrorModel m = BuildGnssClockModel(cfg, "rx.clock");
  EXPECT_EQ(m.model.F, M({{0, 1}, {0, 0}}));
  EXPECT_EQ(m.model.states.name(1), "rx.clock.d");
  EXPECT_EQ(m.model.output_names, std::vector<std::string>{"rx.clock.bias"});
  EXPECT_EQ(m.P0, M({{100, 0}, {0, 1}}));
  // From P0 = 0: P_bb = q_b t + q_d t^3/3, P_bd = q_d t^2/2, P_dd = q_d t.
  const double t = 30.0;
  const DiscretizationSummary d = Discretize(m.model.F, m.model.G, m.model.Qc, t);
  EXPECT_NEAR(d.Qd(0, 0), cfg.q_bias * t + cfg.q_drift * t * t * t / 3, 1e-13 * d.Qd(0, 0));
  EXPECT_NEAR(d.Qd(0, 1), cfg.q_drift * t * t / 2, 1e-13 * d.Qd(0, 1));
  EXPECT_NEAR(d.Qd(1, 1), cfg.q_drift * t, 1e-13 * d.Qd(1, 1));
  GnssClockConfig bad;
  bad.q_drift = -1.0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_FALSE(bad.IsValid(nullptr));
  EXPECT_EQ(why.rfind("q_drift", 0), 0u) << why;
  EXPECT_THROW(BuildGnssClockModel(bad), std::invalid_argument);
  EXPECT_THROW(GnssClockConfig::FromAllan(-1.0, 0.0, 0.0, 0.0), std::invalid_argument);
  EXPECT_THROW(GnssClockConfig::FromAllan(1.0, 0.0, 0.0, 0.0, 0.0), std::invalid_argument);
}

// R_aug = R + E R_s E^T is symmetric in exact arithmetic but E R_s E^T need not be bitwise:
// the result must be the exactly symmetric average of the two triangles (an in-place
// `R = 0.5 (R + R^T)` would read entries it had already overwritten).
TEST(Augmentation, MeasurementNoiseRIsExactlySymmetric) {
  int asymmetric_inputs = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const Matrix Rsys = test::RandomPsd(4, 4, seed);
    const Matrix Rs = test::RandomPsd(3, 3, seed + 100);
    const Matrix E = RandomNormal(4, 3, seed + 200);
    const Matrix raw = Rsys + E * Rs * E.transpose();
    if (raw != raw.transpose()) ++asymmetric_inputs;
    const Matrix I4 = Matrix::Identity(4, 4), I3 = Matrix::Identity(3, 3);
    const LinearModel sys = Model("sys", {"a", "b", "c", "d"}, -I4, I4, I4,
                                  {"w1", "w2", "w3", "w4"}, I4, Rsys, {"z1", "z2", "z3", "z4"});
    const LinearModel f = Model("sf", {"x", "y", "z"}, -I3, I3, I3, {"sf.w1", "sf.w2", "sf.w3"},
                                I3, Rs, {"sf.o1", "sf.o2", "sf.o3"});
    const LinearModel a = AugmentMeasurementNoise(sys, E, f);
    EXPECT_TRUE(a.R == a.R.transpose()) << seed;
    for (Eigen::Index j = 0; j < 4; ++j)
      for (Eigen::Index i = 0; i < 4; ++i)
        EXPECT_EQ(a.R(i, j), 0.5 * (raw(i, j) + raw(j, i))) << seed << " " << i << " " << j;
  }
  EXPECT_GT(asymmetric_inputs, 0);  // the rounding case is exercised
}

TEST(Augmentation, ValidationErrors) {
  const LinearModel sys = Oscillator();
  const LinearModel f = GaussMarkovFilter(1.0, 1.0, 1.0, 0.0);
  auto expect_message = [](auto fn, const std::string& part) {
    try {
      fn();
      FAIL() << "no throw, expected: " << part;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_message([&] { AugmentProcessNoise(sys, M({{1, 2}}), f); }, "is 1x2, needs 2x1");
  expect_message([&] { AugmentColouredProcessNoise(sys, {"nope"}, f); }, "no noise named 'nope'");
  expect_message([&] { AugmentColouredProcessNoise(sys, {"w", "u"}, f); }, "2 coloured noises");
  LinearModel correlated = sys;
  correlated.Qc = M({{0.5, 0.1}, {0.1, 0.2}});
  expect_message([&] { AugmentColouredProcessNoise(correlated, {"w"}, f); }, "correlated");
  expect_message([&] { AugmentMeasurementNoise(sys, std::vector<std::string>{"q"}, f); },
                 "no output named 'q'");
  expect_message([&] { AugmentMeasurementNoise(sys, M({{1}, {1}}), f); }, "is 2x1, needs 1x1");
  LinearModel no_out = f;
  no_out.H = Matrix::Zero(0, 1);
  no_out.R = Matrix::Zero(0, 0);
  no_out.output_names.clear();
  expect_message([&] { AugmentProcessNoise(sys, Matrix::Zero(2, 0), no_out); }, "no outputs");
  // Name clash: the same filter twice without a prefix.
  const LinearModel once = AugmentColouredProcessNoise(sys, {"w"}, f);
  EXPECT_THROW(AugmentColouredProcessNoise(once, {"u"}, f), std::invalid_argument);
  EXPECT_NO_THROW(AugmentColouredProcessNoise(once, {"u"}, f, "second"));
  LinearModel broken = sys;
  broken.F = Matrix::Zero(3, 3);
  EXPECT_THROW(AugmentProcessNoise(broken, M({{1}, {1}}), f), std::invalid_argument);
}

}  // namespace
}  // namespace covprop
