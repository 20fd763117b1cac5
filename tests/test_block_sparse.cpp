// BlockSparseMatrix: round trips, exact structure detection, CSC conversion, product hooks,
// symmetric storage, DetectPartition rules and error paths.

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/core/block_sparse.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using test::RandomNormal;
using Storage = BlockSparseMatrix::Storage;

// A random matrix on `part` whose blocks are, by a seeded draw, zero, identity, diagonal or
// dense (identity/diagonal only where the block is square).
Matrix RandomBlockMatrix(const BlockPartition& part, unsigned seed, bool symmetric) {
  std::mt19937 rng(seed);
  const Eigen::Index n = part.dim();
  Matrix M = Matrix::Zero(n, n);
  for (Eigen::Index r = 0; r < part.num_blocks(); ++r)
    for (Eigen::Index c = symmetric ? r : 0; c < part.num_blocks(); ++c) {
      const Eigen::Index nr = part.size(r), nc = part.size(c);
      auto blk = M.block(part.offset(r), part.offset(c), nr, nc);
      const int kind = static_cast<int>(rng() % 4);
      if (kind == 0) continue;
      if (nr == nc && kind == 1) {
        blk.setIdentity();
      } else if (nr == nc && kind == 2) {
        blk.diagonal() = RandomNormal(nr, 1, rng());
      } else {
        blk = RandomNormal(nr, nc, rng());
      }
      if (symmetric && r == c) blk = (0.5 * (blk + blk.transpose())).eval();
      if (symmetric && r != c) M.block(part.offset(c), part.offset(r), nc, nr) = blk.transpose();
    }
  return M;
}

BlockPartition RandomPartition(unsigned seed, int max_blocks = 7, int max_size = 5) {
  std::mt19937 rng(seed);
  std::vector<Eigen::Index> sizes(1 + rng() % max_blocks);
  for (auto& s : sizes) s = static_cast<Eigen::Index>(rng() % (max_size + 1));  // 0 allowed
  if (BlockPartition(sizes).dim() == 0) sizes.push_back(1);
  return BlockPartition(sizes);
}

TEST(BlockPartition, OffsetsBlockOfAndErrors) {
  const BlockPartition p({2, 0, 3});
  EXPECT_EQ(p.dim(), 5);
  EXPECT_EQ(p.num_blocks(), 3);
  EXPECT_EQ(p.offset(2), 2);
  EXPECT_EQ(p.BlockOf(1), 0);
  EXPECT_EQ(p.BlockOf(2), 2);  // the empty block 1 holds nothing
  EXPECT_EQ(p.BlockOf(4), 2);
  EXPECT_THROW(p.BlockOf(5), InputError);
  EXPECT_THROW(BlockPartition({2, -1}), std::invalid_argument);
  EXPECT_EQ(BlockPartition::Uniform(7, 3).sizes(), (std::vector<Eigen::Index>{3, 3, 1}));
  EXPECT_THROW(BlockPartition::Uniform(7, 0), std::invalid_argument);
  EXPECT_EQ(p.ToString(), "[2, 0, 3]");
}

TEST(BlockSparse, DetectsKindsExactly) {
  const BlockPartition p({3, 2, 2});
  Matrix M = Matrix::Zero(7, 7);
  M.block(0, 0, 3, 3) = RandomNormal(3, 3, 1);
  M.block(3, 3, 2, 2).setIdentity();
  M.block(5, 5, 2, 2).diagonal() << 2.0, -3.0;
  M.block(3, 5, 2, 2).diagonal() << 0.5, 0.25;  // off-diagonal square: diagonal kind
  M(0, 6) = 1.0;                                // dense (3 x 2)
  const BlockSparseMatrix B = BlockSparseMatrix::FromDense(M, p);
  EXPECT_EQ(B.Kind(0, 0), BlockKind::kDense);
  EXPECT_EQ(B.Kind(1, 1), BlockKind::kIdentity);
  EXPECT_EQ(B.Kind(2, 2), BlockKind::kDiagonal);
  EXPECT_EQ(B.Kind(1, 2), BlockKind::kDiagonal);
  EXPECT_EQ(B.Kind(0, 2), BlockKind::kDense);
  EXPECT_EQ(B.Kind(1, 0), BlockKind::kZero);
  EXPECT_EQ(B.num_stored_blocks(), 5);
  EXPECT_EQ(B.StoredValues(), 9 + 2 + 2 + 6);
  EXPECT_EQ(B.ToDense(), M);  // exact
  // An entry of 1 + eps is not the identity.
  M(3, 3) = 1.0 + 1e-16 * 4;
  EXPECT_EQ(BlockSparseMatrix::FromDense(M, p).Kind(1, 1), BlockKind::kDiagonal);
  BlockDetectionOptions none;
  none.detect_diagonal = false;
  none.detect_identity = false;
  EXPECT_EQ(BlockSparseMatrix::FromDense(M, p, Storage::kGeneral, none).Kind(2, 2),
            BlockKind::kDense);
}

TEST(BlockSparse, RoundTripsOnRandomStructures) {
  for (unsigned seed = 0; seed < 60; ++seed) {
    const BlockPartition p = RandomPartition(seed);
    const Matrix M = RandomBlockMatrix(p, seed, false);
    const BlockSparseMatrix B = BlockSparseMatrix::FromDense(M, p);
    ASSERT_EQ(B.ToDense(), M) << seed;
    ASSERT_EQ(Matrix(B.ToSparse()), M) << seed;
    for (Eigen::Index r = 0; r < p.num_blocks(); ++r)
      for (Eigen::Index c = 0; c < p.num_blocks(); ++c)
        ASSERT_EQ(B.BlockDense(r, c), M.block(p.offset(r), p.offset(c), p.size(r), p.size(c)));
    const Matrix S = RandomBlockMatrix(p, seed + 1000, true);
    const BlockSparseMatrix BS = BlockSparseMatrix::FromDense(S, p, Storage::kSymmetricUpper);
    ASSERT_EQ(BS.ToDense(), S) << seed;
    ASSERT_EQ(Matrix(BS.ToSparse()), S) << seed;
    const Matrix upper = S.triangularView<Eigen::Upper>();
    ASSERT_EQ(Matrix(BS.ToSparse(true)), upper) << seed;
    for (const auto& b : BS.blocks()) ASSERT_LE(b.row, b.col);
  }
}

TEST(BlockSparse, SymmetricStorageReadsOnlyTheUpperTriangle) {
  const BlockPartition p({2, 3});
  Matrix M = RandomNormal(5, 5, 7);  // not symmetric
  const BlockSparseMatrix B = BlockSparseMatrix::FromDense(M, p, Storage::kSymmetricUpper);
  Matrix expect = M.triangularView<Eigen::Upper>();
  expect.triangularView<Eigen::StrictlyLower>() =
      M.transpose().triangularView<Eigen::StrictlyLower>();
  EXPECT_EQ(B.ToDense(), expect);
}

TEST(BlockSparse, ProductHooksMatchDense) {
  for (unsigned seed = 0; seed < 40; ++seed) {
    const BlockPartition p = RandomPartition(seed + 77);
    const Eigen::Index n = p.dim();
    for (bool sym : {false, true}) {
      const Matrix M = RandomBlockMatrix(p, seed, sym);
      const BlockSparseMatrix B =
          BlockSparseMatrix::FromDense(M, p, sym ? Storage::kSymmetricUpper : Storage::kGeneral);
      const Matrix X = RandomNormal(n, 4, seed + 5);
      Matrix Y;
      B.Multiply(X, &Y);
      const Matrix ref = M * X;
      ASSERT_LE((Y - ref).norm(), 1e-14 * (1.0 + ref.norm())) << seed;
      const Matrix Xt = RandomNormal(3, n, seed + 6);
      B.MultiplyTransposedRight(Xt, &Y);
      const Matrix ref2 = Xt * M.transpose();
      ASSERT_LE((Y - ref2).norm(), 1e-14 * (1.0 + ref2.norm())) << seed;
      const Vector x = RandomNormal(n, 1, seed + 8);
      const Vector y = B * x;
      ASSERT_LE((y - M * x).norm(), 1e-14 * (1.0 + (M * x).norm())) << seed;
    }
  }
}

TEST(BlockSparse, SettersAndErrors) {
  BlockSparseMatrix B(BlockPartition({2, 3}));
  EXPECT_EQ(B.ToDense(), Matrix::Zero(5, 5));
  B.SetIdentity(0, 0);
  B.SetDense(0, 1, Matrix::Ones(2, 3));
  Vector d(3);
  d << 1, 2, 3;
  B.SetDiagonal(1, 1, d);
  Matrix expect = Matrix::Zero(5, 5);
  expect.block(0, 0, 2, 2).setIdentity();
  expect.block(0, 2, 2, 3).setOnes();
  expect.block(2, 2, 3, 3).diagonal() = d;
  EXPECT_EQ(B.ToDense(), expect);
  B.MakeDense(1, 1);
  EXPECT_EQ(B.Kind(1, 1), BlockKind::kDense);
  EXPECT_EQ(B.ToDense(), expect);
  B.SetZero(0, 1);
  expect.block(0, 2, 2, 3).setZero();
  EXPECT_EQ(B.ToDense(), expect);
  EXPECT_THROW(B.SetDense(0, 1, Matrix::Ones(3, 2)), std::invalid_argument);
  EXPECT_THROW(B.SetIdentity(0, 1), std::invalid_argument);  // 2 x 3 is not square
  EXPECT_THROW(B.SetDiagonal(1, 1, Vector::Ones(2)), std::invalid_argument);
  EXPECT_THROW(B.SetDense(2, 0, Matrix::Ones(1, 1)), std::invalid_argument);
  BlockSparseMatrix S(BlockPartition({2, 3}), Storage::kSymmetricUpper);
  EXPECT_THROW(S.SetDense(1, 0, Matrix::Ones(3, 2)), std::invalid_argument);
  EXPECT_THROW(BlockSparseMatrix::FromDense(Matrix::Zero(4, 4), BlockPartition({2, 3})),
               std::invalid_argument);
  EXPECT_THROW(BlockSparseMatrix::FromDense(Matrix::Zero(5, 4), BlockPartition({2, 3})),
               std::invalid_argument);
  Matrix Y;
  EXPECT_THROW(B.Multiply(Matrix::Zero(4, 1), &Y), std::invalid_argument);
  EXPECT_THROW(B.MultiplyTransposedRight(Matrix::Zero(1, 4), &Y), std::invalid_argument);
  Matrix nan = Matrix::Zero(5, 5);
  nan(0, 4) = std::nan("");
  EXPECT_FALSE(BlockSparseMatrix::FromDense(nan, BlockPartition({2, 3})).AllFinite());
}

TEST(DetectPartition, NavigationPlusDiagonalSensors) {
  // 9 dense navigation rows driven by 60 sensor states with diagonal dynamics.
  const Eigen::Index n = 69;
  Matrix Phi = Matrix::Zero(n, n);
  Phi.topRows(9) = RandomNormal(9, n, 3);
  for (Eigen::Index i = 9; i < n; ++i) Phi(i, i) = i % 3 == 0 ? 1.0 : 0.99;
  const BlockPartition p = DetectPartition(Phi);
  EXPECT_EQ(p.sizes(), (std::vector<Eigen::Index>{9, 60}));
  const BlockSparseMatrix B = BlockSparseMatrix::FromDense(Phi, p);
  EXPECT_EQ(B.Kind(1, 1), BlockKind::kDiagonal);
  EXPECT_EQ(B.Kind(1, 0), BlockKind::kZero);
}

TEST(DetectPartition, ComponentsAndSingletonRuns) {
  // No hubs: components {0,1}, {2}, {3}, {4,5,6} (6 couples back to 4), {7}.
  Matrix Phi = Matrix::Identity(8, 8);
  Phi(0, 1) = 0.1;
  Phi(6, 4) = 0.2;
  const BlockPartition p = DetectPartition(Phi);
  EXPECT_EQ(p.sizes(), (std::vector<Eigen::Index>{2, 2, 3, 1}));
  PartitionDetectionOptions no_merge;
  no_merge.merge_singletons = false;
  EXPECT_EQ(DetectPartition(Phi, no_merge).sizes(), (std::vector<Eigen::Index>{2, 1, 1, 3, 1}));
  // A hub at index 2 (row with many entries): the leading part becomes [0, 3).
  Matrix H = Matrix::Identity(30, 30);
  H.row(2).setConstant(0.5);
  const BlockPartition q = DetectPartition(H);
  EXPECT_EQ(q.sizes(), (std::vector<Eigen::Index>{3, 27}));
  EXPECT_EQ(DetectPartition(Matrix::Ones(5, 5)).sizes(), (std::vector<Eigen::Index>{5}));
  EXPECT_THROW(DetectPartition(Matrix::Zero(2, 3)), std::invalid_argument);
}

// hub_threshold < 0 is invalid: IsValid names it and DetectPartition() throws InputError
// "PartitionDetectionOptions: <reason>"; 0 (the automatic threshold) is valid.
TEST(DetectPartition, OptionsIsValid) {
  PartitionDetectionOptions o;
  std::string why = "unchanged";
  EXPECT_TRUE(o.IsValid(&why));
  EXPECT_EQ(why, "unchanged");
  o.hub_threshold = 3;
  EXPECT_TRUE(o.IsValid(nullptr));
  o.hub_threshold = -1;
  EXPECT_FALSE(o.IsValid(nullptr));
  ASSERT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why.rfind("hub_threshold", 0), 0u) << why;
  try {
    (void)DetectPartition(Matrix::Identity(4, 4), o);
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "PartitionDetectionOptions: " + why);
  }
}

// Every combination of the two detection switches is meaningful, so every one is valid and
// FromDense() takes it.
TEST(BlockSparse, DetectionOptionsAreAlwaysValid) {
  const BlockPartition p({2});
  for (const bool identity : {false, true})
    for (const bool diagonal : {false, true}) {
      BlockDetectionOptions o;
      o.detect_identity = identity;
      o.detect_diagonal = diagonal;
      std::string why = "unchanged";
      EXPECT_TRUE(o.IsValid(&why));
      EXPECT_EQ(why, "unchanged");
      EXPECT_EQ(BlockSparseMatrix::FromDense(Matrix::Identity(2, 2), p, Storage::kGeneral, o)
                    .Kind(0, 0),
                identity ? BlockKind::kIdentity : diagonal ? BlockKind::kDiagonal
                                                           : BlockKind::kDense);
    }
}

}  // namespace
}  // namespace covprop
