// Block-sparse propagation P <- Phi P Phi^T + Qd against the dense reference on random block
// structures, multi-step, block-sparse P, thread-count independence, allocation-free steps
// (tests/allocation_counter.hpp), long-run symmetry/PSD, overflow and error paths; the kernel
// a summary reports; BlockPropagatorOptions::IsValid.

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "covprop/core/block_sparse.hpp"
#include "covprop/core/error.hpp"
#include "covprop/solvers/block_propagation.hpp"
#include "covprop/solvers/internal/diagonal_tail_kernel.hpp"
#include "covprop/solvers/propagation.hpp"
#include "test_support.hpp"

#include "allocation_counter.hpp"

using covprop::test::AllocationsDuring;

namespace covprop {
namespace {

using test::RandomNormal;
using Storage = BlockSparseMatrix::Storage;

// The dense reference step, written out here (independent of the library).
Matrix DenseSteps(const Matrix& Phi, const Matrix& Qd, Matrix P, int steps) {
  for (int k = 0; k < steps; ++k) {
    const Matrix T = Phi * P;
    P = T * Phi.transpose() + Qd;
  }
  return P;
}

// Random block structure: each block of Phi zero, identity, diagonal or dense, scaled so that
// Phi has spectral radius <= 0.95 (entries bounded by the row sum norm).
struct Case {
  BlockPartition part;
  Matrix Phi, Qd, P0;
};

Case RandomCase(unsigned seed, int max_blocks, int max_size, bool all_dense = false) {
  std::mt19937 rng(seed);
  std::vector<Eigen::Index> sizes(1 + rng() % max_blocks);
  for (auto& s : sizes) s = static_cast<Eigen::Index>(rng() % (max_size + 1));
  if (BlockPartition(sizes).dim() == 0) sizes.push_back(1 + rng() % 3);
  Case c;
  c.part = BlockPartition(sizes);
  const Eigen::Index n = c.part.dim();
  c.Phi = Matrix::Zero(n, n);
  for (Eigen::Index r = 0; r < c.part.num_blocks(); ++r)
    for (Eigen::Index q = 0; q < c.part.num_blocks(); ++q) {
      const Eigen::Index nr = c.part.size(r), nc = c.part.size(q);
      auto blk = c.Phi.block(c.part.offset(r), c.part.offset(q), nr, nc);
      const int kind = all_dense ? 3 : static_cast<int>(rng() % 5);  // 0, 4: zero
      if (kind == 0 || kind == 4) continue;
      if (nr == nc && kind == 1) {
        blk.setIdentity();
      } else if (nr == nc && kind == 2) {
        blk.diagonal() = RandomNormal(nr, 1, rng());
      } else {
        blk = RandomNormal(nr, nc, rng());
      }
    }
  const double norm = c.Phi.cwiseAbs().rowwise().sum().maxCoeff();
  if (norm > 0) c.Phi *= 0.95 / norm;
  // Identity blocks do not survive the scaling; put exact identities back on some diagonal
  // blocks whose block row is otherwise zero (keeps the identity paths exercised, stable).
  for (Eigen::Index r = 0; r < c.part.num_blocks(); ++r) {
    auto row = c.Phi.middleRows(c.part.offset(r), c.part.size(r));
    if (!all_dense && c.part.size(r) > 0 && rng() % 3 == 0) {
      row.setZero();
      c.Phi.block(c.part.offset(r), c.part.offset(r), c.part.size(r), c.part.size(r)).setIdentity();
    }
  }
  c.Qd = test::RandomPsd(n, std::max<Eigen::Index>(1, n / 2), seed + 11);
  // Zero some Qd blocks (exact), keeping symmetry.
  for (Eigen::Index r = 0; r < c.part.num_blocks(); ++r)
    for (Eigen::Index q = r + 1; q < c.part.num_blocks(); ++q)
      if (rng() % 2) {
        c.Qd.block(c.part.offset(r), c.part.offset(q), c.part.size(r), c.part.size(q)).setZero();
        c.Qd.block(c.part.offset(q), c.part.offset(r), c.part.size(q), c.part.size(r)).setZero();
      }
  c.P0 = test::RandomPsd(n, n, seed + 12);
  return c;
}

double RelDiff(const Matrix& a, const Matrix& b) {
  const double nb = b.norm();
  return nb > 0 ? (a - b).norm() / nb : a.norm();
}

void CheckCase(const Case& c, int steps, const BlockPropagatorOptions& options, unsigned seed) {
  BlockPropagator prop(BlockSparseMatrix::FromDense(c.Phi, c.part),
                       BlockSparseMatrix::FromDense(c.Qd, c.part, Storage::kSymmetricUpper),
                       options);
  Matrix P = c.P0;
  const PropagationSummary s = prop.Propagate(&P, steps);
  ASSERT_EQ(s.status, Status::kSuccess) << seed;
  ASSERT_EQ(s.steps, steps);
  const Matrix ref = DenseSteps(c.Phi, c.Qd, c.P0, steps);
  ASSERT_LE(RelDiff(P, ref), 2e-14) << "seed " << seed << " partition " << c.part.ToString();
  ASSERT_TRUE(test::RelativeAsymmetry(P) == 0.0) << seed;  // exactly symmetric
}

TEST(BlockPropagation, MatchesDenseOnRandomStructures) {
  for (unsigned seed = 0; seed < 150; ++seed) {
    const Case c = RandomCase(seed, 6, 6);
    CheckCase(c, 1 + static_cast<int>(seed % 3), BlockPropagatorOptions{}, seed);
  }
}

TEST(BlockPropagation, MatchesDenseWithSplitBlocksAndTriads) {
  BlockPropagatorOptions small;
  small.max_block = 2;  // refines every block: sub-blocks of identity/diagonal/dense blocks
  for (unsigned seed = 200; seed < 260; ++seed) CheckCase(RandomCase(seed, 5, 7), 2, small, seed);
  BlockPropagatorOptions triads;
  triads.max_block = 3;  // 3 x 3 fixed-size path
  for (unsigned seed = 300; seed < 330; ++seed) {
    std::vector<Eigen::Index> sizes(5, 3);
    // All-triad partition with dense blocks.
    Case t;
    t.part = BlockPartition(sizes);
    t.Phi = RandomNormal(15, 15, seed) / 8.0;
    t.Qd = test::RandomPsd(15, 4, seed + 1);
    t.P0 = test::RandomPsd(15, 15, seed + 2);
    CheckCase(t, 3, triads, seed);
  }
}

TEST(BlockPropagation, AllDenseAndOneByOneBlocks) {
  for (unsigned seed = 400; seed < 420; ++seed) {
    CheckCase(RandomCase(seed, 4, 8, /*all_dense=*/true), 2, BlockPropagatorOptions{}, seed);
    CheckCase(RandomCase(seed, 12, 1), 2, BlockPropagatorOptions{}, seed);  // 1x1 and empty
  }
}

TEST(BlockPropagation, MultiStepLongRunAgainstDense) {
  const Case c = RandomCase(7, 5, 6);
  CheckCase(c, 200, BlockPropagatorOptions{}, 7);
}

TEST(BlockPropagation, ParallelResultIndependentOfThreadCount) {
  // n >= parallel_min_dim so TBB runs; the result must be bitwise equal for 1 and 2 threads.
  const Eigen::Index n = 340;
  Matrix Phi = Matrix::Zero(n, n);
  Phi.topRows(9) = RandomNormal(9, n, 1) / 40.0;
  for (Eigen::Index i = 9; i < n; ++i) Phi(i, i) = 0.999 - 1e-4 * static_cast<double>(i % 7);
  Phi.block(0, 0, 9, 9) += Matrix::Identity(9, 9) * 0.5;
  Matrix Qd = Matrix::Zero(n, n);
  Qd.diagonal().setConstant(1e-3);
  Qd.topLeftCorner(9, 9) = test::RandomPsd(9, 9, 2);
  const Matrix P0 = test::RandomPsd(n, 20, 3);
  const BlockPartition part = DetectPartition(Phi);
  ASSERT_EQ(part.sizes(), (std::vector<Eigen::Index>{9, n - 9}));
  BlockPropagatorOptions options;
  options.max_block = 40;
  Matrix P1 = P0, P2 = P0;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    BlockPropagator prop(BlockSparseMatrix::FromDense(Phi, part),
                         BlockSparseMatrix::FromDense(Qd, part, Storage::kSymmetricUpper), options);
    prop.Propagate(&P1, 4);
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 4);
    BlockPropagator prop(BlockSparseMatrix::FromDense(Phi, part),
                         BlockSparseMatrix::FromDense(Qd, part, Storage::kSymmetricUpper), options);
    prop.Propagate(&P2, 4);
  }
  EXPECT_TRUE(P1 == P2);
  EXPECT_LE(RelDiff(P1, DenseSteps(Phi, Qd, P0, 4)), 1e-14);
}

TEST(BlockPropagation, StepsAllocateNothing) {
  const Eigen::Index n = 69;
  Matrix Phi = Matrix::Zero(n, n);
  Phi.topRows(9) = RandomNormal(9, n, 5) / 30.0;
  for (Eigen::Index i = 9; i < n; ++i) Phi(i, i) = i % 2 ? 1.0 : 0.999;
  Phi.block(21, 21, 3, 3) = RandomNormal(3, 3, 6) / 4.0;  // a dense triad
  const Matrix Qd = test::RandomPsd(n, 5, 7);
  const BlockPartition part = DetectPartition(Phi);
  BlockPropagator prop(BlockSparseMatrix::FromDense(Phi, part),
                       BlockSparseMatrix::FromDense(Qd, part, Storage::kSymmetricUpper));
  Matrix P = test::RandomPsd(n, n, 8);
  const Matrix P0 = P;
  prop.Propagate(&P, 1);  // warm-up (nothing should be lazily allocated, but be fair)
  PropagationSummary s;
  // The summary's strings/vectors are built around the loop; the loop itself must not
  // allocate: compare with a zero-step call, which does everything but the loop.
  const long with_loop = AllocationsDuring([&] { s = prop.Propagate(&P, 50); });
  const long without_loop = AllocationsDuring([&] { prop.Propagate(&P, 0); });
  EXPECT_EQ(with_loop, without_loop);
  EXPECT_EQ(s.status, Status::kSuccess);

  // Block-sparse P: after the first call (pattern closure), steps allocate nothing either.
  BlockSparseMatrix Pb = BlockSparseMatrix::FromDense(P0, part, Storage::kSymmetricUpper);
  prop.Propagate(&Pb, 1);
  EXPECT_EQ(AllocationsDuring([&] { prop.Propagate(&Pb, 30); }),
            AllocationsDuring([&] { prop.Propagate(&Pb, 0); }));
}

TEST(BlockPropagation, BlockSparsePKeepsStructuralZeros) {
  // Two decoupled components plus a third one never excited: P's closure has zero blocks.
  const BlockPartition part({3, 2, 4});
  Matrix Phi = Matrix::Zero(9, 9);
  Phi.block(0, 0, 3, 3) = RandomNormal(3, 3, 1) / 3.0;
  Phi.block(3, 3, 2, 2) = RandomNormal(2, 2, 2) / 3.0;
  Phi.block(5, 5, 4, 4).diagonal().setConstant(0.9);
  Phi.block(0, 3, 3, 2) = RandomNormal(3, 2, 3) / 3.0;  // block 1 drives block 0
  Matrix Qd = Matrix::Zero(9, 9);
  Qd.block(0, 0, 3, 3) = test::RandomPsd(3, 3, 4);
  Qd.block(3, 3, 2, 2) = test::RandomPsd(2, 2, 5);
  Matrix P0 = Matrix::Zero(9, 9);
  P0.block(3, 3, 2, 2) = test::RandomPsd(2, 2, 6);
  P0.block(5, 5, 4, 4) = test::RandomPsd(4, 4, 7);
  BlockPropagator prop(BlockSparseMatrix::FromDense(Phi, part),
                       BlockSparseMatrix::FromDense(Qd, part, Storage::kSymmetricUpper));
  BlockSparseMatrix P = BlockSparseMatrix::FromDense(P0, part, Storage::kSymmetricUpper);
  const PropagationSummary s = prop.Propagate(&P, 5);
  ASSERT_EQ(s.status, Status::kSuccess);
  const Matrix ref = DenseSteps(Phi, Qd, P0, 5);
  EXPECT_LE(RelDiff(P.ToDense(), ref), 1e-14);
  EXPECT_EQ(P.Kind(0, 2), BlockKind::kZero);  // never coupled
  EXPECT_EQ(P.Kind(1, 2), BlockKind::kZero);
  EXPECT_EQ(P.Kind(0, 1), BlockKind::kDense);
  // Continue: same pattern, more steps, still the dense result.
  prop.Propagate(&P, 3);
  EXPECT_LE(RelDiff(P.ToDense(), DenseSteps(Phi, Qd, P0, 8)), 1e-14);
}

TEST(BlockPropagation, LongRunStaysSymmetricAndPsd) {
  // 1e5 steps of a small stable model: exactly symmetric, PSD, and at the Stein steady state.
  const BlockPartition part({3, 3});
  Matrix Phi = Matrix::Zero(6, 6);
  Phi.block(0, 0, 3, 3) = test::RandomStableDiscrete(3, 9, 0.9);
  Phi.block(0, 3, 3, 3) = RandomNormal(3, 3, 10) * 0.1;
  Phi.block(3, 3, 3, 3).diagonal() << 0.99, 0.95, 0.5;
  const Matrix Qd = test::RandomPsd(6, 2, 11);  // singular Qd
  Matrix P = Matrix::Identity(6, 6);
  BlockPropagator prop(BlockSparseMatrix::FromDense(Phi, part),
                       BlockSparseMatrix::FromDense(Qd, part, Storage::kSymmetricUpper));
  ASSERT_EQ(prop.Propagate(&P, 100000).status, Status::kSuccess);
  EXPECT_EQ(test::RelativeAsymmetry(P), 0.0);
  EXPECT_GE(test::RelativeMinEigenvalue(P), -1e-13);
  const Matrix residual = Phi * P * Phi.transpose() + Qd - P;
  EXPECT_LE(residual.norm() / P.norm(), 1e-13);
}

TEST(BlockPropagation, OverflowKeepsLastFiniteIterate) {
  const BlockPartition part({1, 1});
  Matrix Phi(2, 2);
  Phi << 1e100, 0, 0, 0.5;
  const Matrix Qd = Matrix::Identity(2, 2);
  BlockPropagator prop(BlockSparseMatrix::FromDense(Phi, part),
                       BlockSparseMatrix::FromDense(Qd, part, Storage::kSymmetricUpper));
  Matrix P = Matrix::Identity(2, 2);
  const PropagationSummary s = prop.Propagate(&P, 10);
  EXPECT_EQ(s.status, Status::kOverflow);
  // Step 1: P00 = 1e200 + 1 (finite); step 2: 1e100^2 * 1e200 = inf.
  EXPECT_EQ(s.steps, 1);
  EXPECT_TRUE(P.allFinite());
  EXPECT_DOUBLE_EQ(P(0, 0), 1e200);
  EXPECT_DOUBLE_EQ(P(1, 1), 1.25);
}

TEST(BlockPropagation, ErrorPaths) {
  const BlockPartition part({2, 2});
  const BlockSparseMatrix Phi = BlockSparseMatrix::FromDense(Matrix::Identity(4, 4), part);
  const BlockSparseMatrix Qd =
      BlockSparseMatrix::FromDense(Matrix::Identity(4, 4), part, Storage::kSymmetricUpper);
  BlockPropagator prop;
  Matrix P = Matrix::Identity(4, 4);
  EXPECT_THROW(prop.Propagate(&P, 1), std::invalid_argument);  // not prepared
  EXPECT_THROW(prop.Prepare(Phi, BlockSparseMatrix::FromDense(Matrix::Identity(4, 4),
                                                              BlockPartition({1, 3}))),
               std::invalid_argument);
  EXPECT_THROW(prop.Prepare(Qd, Qd), std::invalid_argument);  // symmetric Phi storage
  BlockPropagatorOptions bad;
  bad.max_block = 0;
  EXPECT_THROW(prop.Prepare(Phi, Qd, bad), std::invalid_argument);
  Matrix inf = Matrix::Identity(4, 4);
  inf(0, 3) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(prop.Prepare(BlockSparseMatrix::FromDense(inf, part), Qd), std::invalid_argument);
  prop.Prepare(Phi, Qd);
  Matrix wrong = Matrix::Identity(3, 3);
  EXPECT_THROW(prop.Propagate(&wrong, 1), std::invalid_argument);
  EXPECT_THROW(prop.Propagate(&P, -1), std::invalid_argument);
  EXPECT_THROW(prop.Propagate(static_cast<Matrix*>(nullptr), 1), std::invalid_argument);
  BlockSparseMatrix general = BlockSparseMatrix::FromDense(P, part);
  EXPECT_THROW(prop.Propagate(&general, 1), std::invalid_argument);
  BlockSparseMatrix other =
      BlockSparseMatrix::FromDense(P, BlockPartition({1, 3}), Storage::kSymmetricUpper);
  EXPECT_THROW(prop.Propagate(&other, 1), std::invalid_argument);
  // One-call form: asymmetric input and a partition of the wrong size are refused.
  Matrix asym = Matrix::Identity(4, 4);
  asym(0, 1) = 1.0;
  EXPECT_THROW(PropagateBlockSparse(Matrix::Identity(4, 4), asym, &P, 1), std::invalid_argument);
  const BlockPartition three({3});
  EXPECT_THROW(PropagateBlockSparse(Matrix::Identity(4, 4), Matrix::Identity(4, 4), &P, 1, &three),
               std::invalid_argument);
}

// Each invalid field: IsValid false with a reason naming it, Prepare() throws InputError
// "BlockPropagatorOptions: <reason>" and leaves the propagator unprepared.
TEST(BlockPropagation, OptionsIsValid) {
  std::string why = "unchanged";
  EXPECT_TRUE(BlockPropagatorOptions{}.IsValid(&why));
  EXPECT_EQ(why, "unchanged");
  const BlockPartition part({2, 2});
  const BlockSparseMatrix Phi = BlockSparseMatrix::FromDense(Matrix::Identity(4, 4), part);
  const BlockSparseMatrix Qd =
      BlockSparseMatrix::FromDense(Matrix::Identity(4, 4), part, Storage::kSymmetricUpper);
  const auto expect_invalid = [&](const BlockPropagatorOptions& o, const std::string& field) {
    std::string reason;
    EXPECT_FALSE(o.IsValid(&reason)) << field;
    EXPECT_FALSE(o.IsValid(nullptr)) << field;
    EXPECT_EQ(reason.rfind(field, 0), 0u) << reason;  // the reason starts with the field
    BlockPropagator prop;
    try {
      prop.Prepare(Phi, Qd, o);
      ADD_FAILURE() << "no exception for " << field;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), "BlockPropagatorOptions: " + reason);
    }
    EXPECT_FALSE(prop.prepared());
  };
  BlockPropagatorOptions o;
  o.max_block = 0;
  expect_invalid(o, "max_block");
  o = {};
  o.num_threads = -2;
  expect_invalid(o, "num_threads");
  o = {};
  o.parallel_min_dim = -1;
  expect_invalid(o, "parallel_min_dim");
  o = {};
  o.diagonal_tail_parallel_min_dim = -1;
  expect_invalid(o, "diagonal_tail_parallel_min_dim");
  o = {};
  o.diagonal_tail_isa = "sse9";
  expect_invalid(o, "diagonal_tail_isa");
  o.diagonal_tail_isa = "baseline";  // every x86-64 CPU runs it
  EXPECT_TRUE(o.IsValid(nullptr));
}

}  // namespace
}  // namespace covprop

// ------------------------------------------------------------ head/diagonal-tail kernel

namespace covprop {
namespace {

// Phi with head rows at arbitrary positions (any entries) and a diagonal tail (ones, zeros and
// random d_i), Qd with a dense head part and a sparse symmetric tail part.
Case HeadTailCase(unsigned seed, Eigen::Index n, Eigen::Index heads) {
  std::mt19937 rng(seed);
  Case c;
  c.Phi = Matrix::Zero(n, n);
  std::vector<Eigen::Index> head;
  while (static_cast<Eigen::Index>(head.size()) < heads) {
    const Eigen::Index r = static_cast<Eigen::Index>(rng() % static_cast<unsigned>(n));
    if (std::find(head.begin(), head.end(), r) == head.end()) head.push_back(r);
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    const int kind = static_cast<int>(rng() % 4);
    c.Phi(i, i) = kind == 0 ? 1.0 : kind == 1 ? 0.0 : 0.9 * std::tanh(RandomNormal(1, 1, rng())(0));
  }
  for (Eigen::Index r : head) c.Phi.row(r) = RandomNormal(1, n, rng()) / std::sqrt(double(n));
  Matrix Q = Matrix::Zero(n, n);
  const Matrix G = RandomNormal(n, 3, rng());
  for (Eigen::Index r : head) Q.row(r) = G.row(r) * G.transpose();
  Q = (Q + Q.transpose()).eval();
  for (Eigen::Index r : head) Q(r, r) += 5.0;
  for (Eigen::Index i = 0; i < n; ++i) Q(i, i) += 1.0 + static_cast<double>(rng() % 3);
  for (int e = 0; e < 6; ++e) {  // a few symmetric tail couplings (ramp-like 2 x 2 blocks)
    const Eigen::Index a = rng() % n, b = rng() % n;
    if (a == b) continue;
    Q(a, b) += 0.25;
    Q(b, a) += 0.25;
  }
  c.Qd = Q;
  c.P0 = test::RandomPsd(n, n, seed + 3);
  c.part = DetectPartition(c.Phi);
  return c;
}

TEST(DiagonalTailKernel, MatchesDenseAndBlockKernel) {
  // Sizes around the vector lengths (8, 4, 2), head counts across the 8/12-row groups, 0 heads.
  const std::vector<std::pair<Eigen::Index, Eigen::Index>> shapes = {
      {5, 1}, {8, 2}, {13, 3}, {17, 0}, {31, 7}, {64, 9}, {69, 15}, {70, 13}, {101, 25}};
  unsigned seed = 100;
  for (const auto& [n, h] : shapes) {
    const Case c = HeadTailCase(++seed, n, h);
    BlockPropagatorOptions tail, block;
    block.diagonal_tail = false;
    BlockPropagator pt(BlockSparseMatrix::FromDense(c.Phi, c.part),
                       BlockSparseMatrix::FromDense(c.Qd, c.part, Storage::kSymmetricUpper), tail);
    BlockPropagator pb(BlockSparseMatrix::FromDense(c.Phi, c.part),
                       BlockSparseMatrix::FromDense(c.Qd, c.part, Storage::kSymmetricUpper), block);
    ASSERT_EQ(pt.kernel().rfind("diagonal-tail/", 0), 0u) << n << " " << h << " " << pt.kernel();
    ASSERT_EQ(pt.head_rows(), h);
    ASSERT_EQ(pb.kernel(), "block");
    Matrix P1 = c.P0, P2 = c.P0;
    const PropagationSummary st = pt.Propagate(&P1, 3), sb = pb.Propagate(&P2, 3);
    ASSERT_EQ(st.status, Status::kSuccess);
    ASSERT_EQ(sb.status, Status::kSuccess);
    EXPECT_EQ(st.method, PropagationMethod::kDiagonalTail) << n << " " << h;
    EXPECT_EQ(sb.method, PropagationMethod::kBlockSparse) << n << " " << h;
    const Matrix ref = DenseSteps(c.Phi, c.Qd, c.P0, 3);
    EXPECT_LE(RelDiff(P1, ref), 1e-14) << "n=" << n << " h=" << h;
    EXPECT_LE(RelDiff(P2, ref), 1e-14) << "n=" << n << " h=" << h;
    EXPECT_EQ(test::RelativeAsymmetry(P1), 0.0) << "n=" << n << " h=" << h;
  }
}

TEST(DiagonalTailKernel, UsedOnlyForFewHeadRows) {
  const Case many = HeadTailCase(7, 40, 11);  // 11 > 40 / 4: the block kernel
  BlockPropagator p(BlockSparseMatrix::FromDense(many.Phi, many.part),
                    BlockSparseMatrix::FromDense(many.Qd, many.part, Storage::kSymmetricUpper));
  EXPECT_EQ(p.kernel(), "block");
  EXPECT_EQ(p.head_rows(), 0);
  Matrix P = many.P0;
  EXPECT_EQ(p.Propagate(&P, 2).method, PropagationMethod::kBlockSparse);
  EXPECT_LE(RelDiff(P, DenseSteps(many.Phi, many.Qd, many.P0, 2)), 1e-14);
}

// A propagator prepared with the head/diagonal-tail kernel runs it on dense P only: a
// block-sparse P goes through the block kernel, and the summaries say so.
TEST(DiagonalTailKernel, SummaryReportsTheKernelThatRan) {
  const Case c = HeadTailCase(9, 31, 7);
  BlockPropagator prop(BlockSparseMatrix::FromDense(c.Phi, c.part),
                       BlockSparseMatrix::FromDense(c.Qd, c.part, Storage::kSymmetricUpper));
  ASSERT_EQ(prop.kernel().rfind("diagonal-tail/", 0), 0u);
  Matrix P = c.P0;
  EXPECT_EQ(prop.Propagate(&P, 2).method, PropagationMethod::kDiagonalTail);
  BlockSparseMatrix Pb = BlockSparseMatrix::FromDense(c.P0, c.part, Storage::kSymmetricUpper);
  EXPECT_EQ(prop.Propagate(&Pb, 2).method, PropagationMethod::kBlockSparse);
  EXPECT_LE(RelDiff(Pb.ToDense(), P), 1e-14);  // the two kernels agree
  EXPECT_EQ(prop.Propagate(&P, 0).method, PropagationMethod::kDiagonalTail);  // zero steps too
}

TEST(DiagonalTailKernel, ParallelBitwiseEqualAndReadsOnlyTheUpperTriangle) {
  const Eigen::Index n = 333;  // >= parallel_min_dim, not a multiple of 64 or 8
  const Case c = HeadTailCase(21, n, 9);
  Matrix P0 = c.P0;
  Matrix garbage = P0;  // only the upper triangle is the input: poison the strict lower one
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j + 1; i < n; ++i) garbage(i, j) = std::nan("");
  Matrix P1 = garbage, P2 = garbage;
  BlockPropagatorOptions options;
  options.diagonal_tail_parallel_min_dim = 300;  // TBB at this size
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    BlockPropagator prop(BlockSparseMatrix::FromDense(c.Phi, c.part),
                         BlockSparseMatrix::FromDense(c.Qd, c.part, Storage::kSymmetricUpper),
                         options);
    ASSERT_EQ(prop.Propagate(&P1, 5).status, Status::kSuccess);
  }
  {
    tbb::global_control four(tbb::global_control::max_allowed_parallelism, 4);
    BlockPropagator prop(BlockSparseMatrix::FromDense(c.Phi, c.part),
                         BlockSparseMatrix::FromDense(c.Qd, c.part, Storage::kSymmetricUpper),
                         options);
    ASSERT_EQ(prop.Propagate(&P2, 5).status, Status::kSuccess);
  }
  EXPECT_TRUE(P1 == P2);
  EXPECT_EQ(test::RelativeAsymmetry(P1), 0.0);
  EXPECT_LE(RelDiff(P1, DenseSteps(c.Phi, c.Qd, P0, 5)), 1e-14);
}

TEST(DiagonalTailKernel, OverflowInHeadOrTailKeepsLastFiniteIterate) {
  for (int where = 0; where < 2; ++where) {
    Case c = HeadTailCase(31 + where, 20, 2);
    // where 0: a tail state explodes; where 1: the head rows do.
    Eigen::Index victim = 0;
    while (c.Phi.row(victim).cwiseAbs().sum() != std::abs(c.Phi(victim, victim)) == (where == 0))
      ++victim;
    if (where == 0) c.Phi(victim, victim) = 1e100;
    else c.Phi.row(victim) *= 1e100;
    BlockPropagator prop(BlockSparseMatrix::FromDense(c.Phi, c.part),
                         BlockSparseMatrix::FromDense(c.Qd, c.part, Storage::kSymmetricUpper));
    ASSERT_EQ(prop.kernel().rfind("diagonal-tail/", 0), 0u);
    Matrix P = c.P0;
    const PropagationSummary s = prop.Propagate(&P, 50);
    EXPECT_EQ(s.status, Status::kOverflow) << where;
    EXPECT_GE(s.steps, 1) << where;
    EXPECT_LT(s.steps, 50) << where;
    EXPECT_TRUE(P.allFinite()) << where;
    // The last finite iterate is the s.steps-th (the dense reference multiplies structural
    // zeros by huge entries and can turn NaN earlier, so compare where it is finite).
    const Matrix ref = DenseSteps(c.Phi, c.Qd, c.P0, static_cast<int>(s.steps));
    if (ref.allFinite())  // max-norms: the entries are near overflow, squares would overflow
      EXPECT_LE((P - ref).lpNorm<Eigen::Infinity>(), 1e-12 * ref.lpNorm<Eigen::Infinity>())
          << where;
    Matrix one_more = P;
    EXPECT_FALSE(DenseSteps(c.Phi, c.Qd, one_more, 1).allFinite()) << where;
  }
}


// Every instruction-set variant of the kernel this CPU runs, on shapes around the vector
// lengths and the task/column-block boundaries: one small task (n <= 128), 64-row tasks whose
// last one is shorter than a vector (261 = 4 * 64 + 5: scalar rows) or not a multiple of it
// with two column blocks (333: the overlapping last vector keeps its finished lanes' T), head
// counts across the 8/12-row groups.
TEST(DiagonalTailKernel, EveryIsaMatchesDense) {
  int count = 0;
  const internal::TailKernels* all = internal::AvailableTailKernels(&count);
  ASSERT_GE(count, 1);
  EXPECT_STREQ(all[count - 1].name, "baseline");
  const std::vector<std::pair<Eigen::Index, Eigen::Index>> shapes = {
      {4, 1}, {9, 2}, {15, 3}, {16, 4}, {23, 5}, {69, 9}, {69, 15}, {127, 13}, {261, 13},
      {333, 9}};
  unsigned seed = 500;
  for (const auto& [n, h] : shapes) {
    const Case c = HeadTailCase(++seed, n, h);
    const Matrix ref = DenseSteps(c.Phi, c.Qd, c.P0, 3);
    for (int v = 0; v < count; ++v) {
      BlockPropagatorOptions options;
      options.diagonal_tail_isa = all[v].name;
      BlockPropagator prop(BlockSparseMatrix::FromDense(c.Phi, c.part),
                           BlockSparseMatrix::FromDense(c.Qd, c.part, Storage::kSymmetricUpper),
                           options);
      ASSERT_EQ(prop.kernel(), std::string("diagonal-tail/") + all[v].name);
      Matrix P = c.P0;
      ASSERT_EQ(prop.Propagate(&P, 3).status, Status::kSuccess);
      EXPECT_LE(RelDiff(P, ref), 1e-14) << all[v].name << " n=" << n << " h=" << h;
      EXPECT_EQ(test::RelativeAsymmetry(P), 0.0) << all[v].name << " n=" << n << " h=" << h;
    }
  }
  BlockPropagatorOptions bad;
  bad.diagonal_tail_isa = "sse9";
  const Case c = HeadTailCase(1, 8, 1);
  EXPECT_THROW(BlockPropagator(BlockSparseMatrix::FromDense(c.Phi, c.part),
                               BlockSparseMatrix::FromDense(c.Qd, c.part, Storage::kSymmetricUpper),
                               bad),
               std::invalid_argument);
}

// The mirror kernel against the plain loop "lower := upper", bit for bit (NaN payloads, -0.0
// against +0.0), on sizes around every tile size; an already symmetric P is left unchanged.
TEST(DiagonalTailKernel, MirrorKernelCopiesTheUpperTriangleBitwise) {
  int count = 0;
  const internal::TailKernels* all = internal::AvailableTailKernels(&count);
  std::mt19937 rng(77);
  for (int v = 0; v < count; ++v)
    for (Eigen::Index n : {1, 2, 3, 5, 7, 8, 9, 12, 16, 17, 23, 31, 64, 69, 70}) {
      Matrix A = RandomNormal(n, n, rng());
      for (int e = 0; e < 5 && n > 1; ++e) {  // special values in both triangles
        const Eigen::Index i = rng() % n, j = rng() % n;
        A(i, j) = e == 0 ? std::nan("1") : e == 1 ? -0.0 : e == 2 ? 0.0 : A(i, j);
      }
      Matrix expected = A;
      for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = j + 1; i < n; ++i) expected(i, j) = expected(j, i);
      Matrix got = A;
      all[v].mirror(got.data(), n);
      EXPECT_EQ(std::memcmp(got.data(), expected.data(), sizeof(double) * n * n), 0)
          << all[v].name << " n=" << n;
      Matrix again = got;  // symmetric now: nothing changes
      all[v].mirror(again.data(), n);
      EXPECT_EQ(std::memcmp(got.data(), again.data(), sizeof(double) * n * n), 0)
          << all[v].name << " n=" << n;
    }
  // One differing lower entry at every position (diagonal tiles, off-diagonal tiles, the last
  // rows and their corner): exactly that entry is restored.
  for (int v = 0; v < count; ++v)
    for (Eigen::Index n : {19, 21}) {
      Matrix S = RandomNormal(n, n, 5);
      S = (S + S.transpose()).eval();
      for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = j + 1; i < n; ++i) {
          Matrix A = S;
          A(i, j) = -0.0 * S(i, j) + 3.0 * (i == n - 1 ? -1.0 : 1.0);
          all[v].mirror(A.data(), n);
          ASSERT_EQ(std::memcmp(A.data(), S.data(), sizeof(double) * n * n), 0)
              << all[v].name << " n=" << n << " at (" << i << ", " << j << ")";
        }
    }
}

// The head product phh = tt^T pht against Eigen.
TEST(DiagonalTailKernel, HeadProductMatchesEigen) {
  int count = 0;
  const internal::TailKernels* all = internal::AvailableTailKernels(&count);
  for (int v = 0; v < count; ++v)
    for (Eigen::Index n : {1, 3, 8, 13, 69})
      for (Eigen::Index h : {1, 2, 4, 7, 9, 15}) {
        const Matrix tt = RandomNormal(n, h, static_cast<unsigned>(10 * n + h));
        const Matrix pht = RandomNormal(n, h, static_cast<unsigned>(10 * n + h + 1));
        Matrix phh = Matrix::Zero(h, h);
        all[v].head_product(tt.data(), pht.data(), n, h, phh.data());
        const Matrix ref = tt.transpose() * pht;  // only its upper triangle is promised
        EXPECT_LE((phh.triangularView<Eigen::Upper>().toDenseMatrix() -
                   ref.triangularView<Eigen::Upper>().toDenseMatrix())
                      .norm(),
                  1e-14 * (tt.norm() * pht.norm()))
            << all[v].name << " n=" << n << " h=" << h;
      }
}

// P whose strict lower triangle disagrees with its upper one (the caller changed P between
// calls, or passed only the upper triangle): the upper triangle is the input, on the small
// one-task path and on the 64-row task path, and the result is the one for the mirrored P.
TEST(DiagonalTailKernel, NonSymmetricInputUsesTheUpperTriangle) {
  for (Eigen::Index n : {69, 333}) {
    const Case c = HeadTailCase(static_cast<unsigned>(n), n, 9);
    BlockPropagator prop(BlockSparseMatrix::FromDense(c.Phi, c.part),
                         BlockSparseMatrix::FromDense(c.Qd, c.part, Storage::kSymmetricUpper));
    Matrix sym = c.P0;
    ASSERT_EQ(prop.Propagate(&sym, 1).status, Status::kSuccess);
    const Matrix after_one = sym;
    // Change only the lower triangle of the iterate, by an amount the result would show.
    Matrix skewed = sym;
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = j + 1; i < n; ++i) skewed(i, j) += 1.0 + 0.01 * static_cast<double>(i);
    skewed(n - 1, 0) = std::numeric_limits<double>::infinity();
    ASSERT_EQ(prop.Propagate(&sym, 2).status, Status::kSuccess);
    ASSERT_EQ(prop.Propagate(&skewed, 2).status, Status::kSuccess);
    EXPECT_TRUE(skewed == sym) << n;  // bitwise: the lower triangle was ignored
    EXPECT_LE(RelDiff(sym, DenseSteps(c.Phi, c.Qd, after_one, 2)), 1e-14) << n;
    // And a change of the upper triangle between calls is seen (mirrored into the lower).
    Matrix changed = after_one;
    changed(0, n - 1) += 1.0;
    Matrix changed_full = changed;
    changed_full(n - 1, 0) = changed_full(0, n - 1);
    ASSERT_EQ(prop.Propagate(&changed, 2).status, Status::kSuccess);
    EXPECT_LE(RelDiff(changed, DenseSteps(c.Phi, c.Qd, changed_full, 2)), 1e-14) << n;
    EXPECT_EQ(test::RelativeAsymmetry(changed), 0.0) << n;
  }
}

// One-step calls on the small path allocate nothing beyond what the summary itself needs
// (a zero-step call builds the same summary).
TEST(DiagonalTailKernel, SingleStepCallsAllocateOnlyTheSummary) {
  const Case c = HeadTailCase(3, 69, 15);
  BlockPropagator prop(BlockSparseMatrix::FromDense(c.Phi, c.part),
                       BlockSparseMatrix::FromDense(c.Qd, c.part, Storage::kSymmetricUpper));
  ASSERT_EQ(prop.kernel().rfind("diagonal-tail/", 0), 0u);
  Matrix P = c.P0;
  prop.Propagate(&P, 1);
  const long one = AllocationsDuring([&] {
    for (int k = 0; k < 20; ++k) prop.Propagate(&P, 1);
  });
  const long zero = AllocationsDuring([&] {
    for (int k = 0; k < 20; ++k) prop.Propagate(&P, 0);
  });
  EXPECT_EQ(one, zero);
}

}  // namespace
}  // namespace covprop
