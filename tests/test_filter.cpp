// Backend API: Predictor (dense and block-sparse P) and the Joseph-form measurement update,
// against the dense recursion, the simple form P - K H P, the information form and a scalar
// closed form; error paths; PredictorOptions::IsValid; the update's summary fields.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "covprop/core/error.hpp"
#include "covprop/solvers/filter.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using test::RandomNormal;
using test::RandomPsd;

double RelDiff(const Matrix& a, const Matrix& b) { return (a - b).norm() / b.norm(); }

// An INS-like block model: 9 dense navigation rows, 12 sensor states with diagonal dynamics.
void InsLike(Matrix* Phi, Matrix* Qd) {
  const Eigen::Index n = 21;
  *Phi = Matrix::Zero(n, n);
  Phi->topRows(9) = RandomNormal(9, n, 21) * 0.05;
  Phi->topLeftCorner(9, 9) += Matrix::Identity(9, 9);
  for (Eigen::Index i = 9; i < n; ++i) (*Phi)(i, i) = i < 15 ? 1.0 : 0.98;
  *Qd = Matrix::Zero(n, n);
  Qd->topLeftCorner(9, 9) = RandomPsd(9, 3, 22) * 1e-4;
  for (Eigen::Index i = 9; i < n; ++i) (*Qd)(i, i) = 1e-6;
}

TEST(Predictor, MatchesDenseRecursion) {
  Matrix Phi, Qd;
  InsLike(&Phi, &Qd);
  Predictor predictor;
  predictor.Prepare(Phi, Qd);
  EXPECT_EQ(predictor.kernel().partition().sizes(), (std::vector<Eigen::Index>{9, 12}));
  Matrix P = RandomPsd(21, 21, 23), ref = P;
  for (int k = 0; k < 20; ++k) {
    ASSERT_EQ(predictor.Predict(&P), Status::kSuccess);
    ref = (Phi * ref * Phi.transpose() + Qd).eval();
  }
  EXPECT_LE(RelDiff(P, ref), 1e-14);
  EXPECT_EQ(test::RelativeAsymmetry(P), 0.0);
  // Block-sparse P gives the same numbers.
  BlockSparseMatrix Pb =
      BlockSparseMatrix::FromDense(RandomPsd(21, 21, 23), predictor.kernel().partition(),
                                   BlockSparseMatrix::Storage::kSymmetricUpper);
  for (int k = 0; k < 20; ++k) ASSERT_EQ(predictor.Predict(&Pb), Status::kSuccess);
  EXPECT_LE(RelDiff(Pb.ToDense(), ref), 1e-14);
  // One-off form.
  Matrix P1 = RandomPsd(21, 21, 23);
  EXPECT_EQ(Predict(Phi, Qd, &P1), Status::kSuccess);
  EXPECT_LE(RelDiff(P1, Phi * RandomPsd(21, 21, 23) * Phi.transpose() + Qd), 1e-14);
}

TEST(Predictor, ErrorPaths) {
  Predictor predictor;
  Matrix P = Matrix::Identity(3, 3);
  EXPECT_THROW((void)predictor.Predict(&P), InputError);  // not prepared
  Matrix asym = Matrix::Identity(3, 3);
  asym(0, 1) = 0.5;
  EXPECT_THROW(predictor.Prepare(Matrix::Identity(3, 3), asym), std::invalid_argument);
  EXPECT_THROW(predictor.Prepare(Matrix::Identity(3, 3), Matrix::Identity(2, 2)),
               std::invalid_argument);
  EXPECT_THROW(predictor.Prepare(Matrix::Identity(3, 2), Matrix::Identity(3, 3)),
               std::invalid_argument);
  PredictorOptions wrong;
  wrong.block_sizes = {1, 1};
  EXPECT_THROW(predictor.Prepare(Matrix::Identity(3, 3), Matrix::Identity(3, 3), wrong),
               std::invalid_argument);
  Matrix nan = Matrix::Identity(3, 3);
  nan(2, 2) = std::nan("");
  EXPECT_THROW(predictor.Prepare(nan, Matrix::Identity(3, 3)), std::invalid_argument);
  Matrix big = Matrix::Identity(3, 3) * 1e200;
  predictor.Prepare(big, Matrix::Identity(3, 3));
  EXPECT_EQ(predictor.Predict(&P), Status::kOverflow);  // a status, never an exception
  EXPECT_EQ(P, Matrix::Identity(3, 3));  // unchanged
  Matrix small = Matrix::Identity(2, 2);
  EXPECT_THROW((void)predictor.Predict(&small), InputError);
}

// Each invalid field: IsValid false with a reason naming it, Prepare() throws InputError
// "PredictorOptions: <reason>".
TEST(Predictor, OptionsIsValid) {
  std::string why = "unchanged";
  EXPECT_TRUE(PredictorOptions{}.IsValid(&why));
  EXPECT_EQ(why, "unchanged");
  const auto expect_invalid = [](const PredictorOptions& o, const std::string& field) {
    std::string reason;
    EXPECT_FALSE(o.IsValid(&reason)) << field;
    EXPECT_FALSE(o.IsValid(nullptr)) << field;
    EXPECT_EQ(reason.rfind(field, 0), 0u) << reason;
    Predictor predictor;
    try {
      predictor.Prepare(Matrix::Identity(3, 3), Matrix::Identity(3, 3), o);
      ADD_FAILURE() << "no exception for " << field;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), "PredictorOptions: " + reason);
    }
  };
  PredictorOptions negative;
  negative.block_sizes = {4, -1};
  expect_invalid(negative, "block_sizes[1]");
  PredictorOptions kernel;
  kernel.kernel.max_block = 0;
  expect_invalid(kernel, "kernel.max_block");
  kernel.kernel.max_block = 96;
  kernel.kernel.num_threads = -1;
  expect_invalid(kernel, "kernel.num_threads");
}

TEST(JosephUpdate, ScalarClosedForm) {
  Matrix P(1, 1), H(1, 1), R(1, 1), K;
  P << 4.0;
  H << 1.0;
  R << 1.0;
  ASSERT_EQ(JosephUpdate(&P, H, R, &K).status, Status::kSuccess);
  EXPECT_NEAR(K(0, 0), 0.8, 1e-15);  // 4 / (4 + 1)
  EXPECT_NEAR(P(0, 0), 0.8, 1e-15);  // 4 * 1 / (4 + 1)
}

TEST(JosephUpdate, EqualsSimpleAndInformationForms) {
  for (unsigned seed = 0; seed < 20; ++seed) {
    const Eigen::Index n = 6 + seed % 5, m = 1 + seed % 4;
    const Matrix P0 = RandomPsd(n, n, seed) + Matrix::Identity(n, n) * 0.1;
    const Matrix H = RandomNormal(m, n, seed + 100);
    const Matrix R = RandomPsd(m, m, seed + 200) + Matrix::Identity(m, m) * 0.01;
    Matrix P = P0, K;
    ASSERT_EQ(JosephUpdate(&P, H, R, &K).status, Status::kSuccess);
    // Simple form with the same (optimal) gain.
    const Matrix S = H * P0 * H.transpose() + R;
    const Matrix Kref = P0 * H.transpose() * S.inverse();
    EXPECT_LE(RelDiff(K, Kref), 1e-10) << seed;
    const Matrix simple = P0 - Kref * H * P0;
    EXPECT_LE(RelDiff(P, simple), 1e-10) << seed;
    // Information form: P+^{-1} = P^{-1} + H^T R^{-1} H.
    const Matrix info = P0.inverse() + H.transpose() * R.inverse() * H;
    EXPECT_LE(RelDiff(P.inverse(), info), 1e-8) << seed;
    EXPECT_EQ(test::RelativeAsymmetry(P), 0.0);
    EXPECT_GE(test::RelativeMinEigenvalue(P), -1e-14);
  }
}

TEST(JosephUpdate, WorkspaceReusedAcrossUpdates) {
  JosephUpdater updater;
  Matrix P = Matrix::Identity(4, 4);
  const Matrix H = RandomNormal(2, 4, 3);
  const Matrix R = Matrix::Identity(2, 2);
  for (int k = 0; k < 5; ++k) {
    const UpdateSummary u = updater.Update(&P, H, R);
    ASSERT_EQ(u.status, Status::kSuccess);
    EXPECT_EQ(u.message, "");
    EXPECT_TRUE(u.warnings.empty());
  }
  // Five identical measurements = one with R / 5 (information adds up).
  Matrix Q = Matrix::Identity(4, 4);
  ASSERT_EQ(JosephUpdate(&Q, H, R / 5.0).status, Status::kSuccess);
  EXPECT_LE(RelDiff(P, Q), 1e-13);
  EXPECT_EQ(updater.gain().rows(), 4);
  EXPECT_EQ(updater.innovation_covariance().rows(), 2);
}

TEST(JosephUpdate, NotPositiveDefiniteAndBadInput) {
  Matrix P = Matrix::Zero(3, 3);
  const Matrix H = Matrix::Identity(1, 3);
  const Matrix R0 = Matrix::Zero(1, 1);
  const UpdateSummary r = JosephUpdate(&P, H, R0);
  EXPECT_EQ(r.status, Status::kNotPositiveDefinite);
  EXPECT_NE(r.message.find("not positive definite"), std::string::npos);
  EXPECT_EQ(P, Matrix::Zero(3, 3));  // unchanged
  Matrix Rneg(1, 1);
  Rneg << -1.0;
  Matrix P1 = Matrix::Identity(3, 3) * 0.5;
  EXPECT_EQ(JosephUpdate(&P1, H, Rneg).status, Status::kNotPositiveDefinite);
  EXPECT_STREQ(ToString(Status::kNotPositiveDefinite), "not-positive-definite");
  Matrix Pi = Matrix::Identity(3, 3);
  EXPECT_THROW(JosephUpdate(&Pi, Matrix::Identity(1, 2), Matrix::Identity(1, 1)),
               std::invalid_argument);
  EXPECT_THROW(JosephUpdate(&Pi, H, Matrix::Identity(2, 2)), std::invalid_argument);
  EXPECT_THROW(JosephUpdate(nullptr, H, Matrix::Identity(1, 1)), std::invalid_argument);
  Matrix Hn = H;
  Hn(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(JosephUpdate(&Pi, Hn, Matrix::Identity(1, 1)), std::invalid_argument);
  EXPECT_THROW(JosephUpdate(&Pi, Matrix::Zero(0, 3), Matrix::Zero(0, 0)), std::invalid_argument);
}

// The update is timed: a 300-state update (several n^3 products) takes far more than the
// clock's resolution, so an unset `seconds` (0) fails.
TEST(JosephUpdate, SummaryIsTimed) {
  const Eigen::Index n = 300;
  Matrix P = RandomPsd(n, n, 5) + Matrix::Identity(n, n);
  const UpdateSummary u = JosephUpdate(&P, RandomNormal(20, n, 6), Matrix::Identity(20, 20));
  ASSERT_EQ(u.status, Status::kSuccess);
  EXPECT_GT(u.seconds, 0.0);
  EXPECT_LT(u.seconds, 60.0);
}

}  // namespace
}  // namespace covprop
