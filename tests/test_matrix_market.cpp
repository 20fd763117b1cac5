// Matrix Market reader and writer: exact round trips, every accepted layout, a real model, and
// every refused input (each error must name the file, the line and the problem).

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/core/matrix_market.hpp"
#include "test_paths.hpp"

namespace covprop {
namespace {

namespace fs = std::filesystem;

/// A fresh directory per test, removed afterwards.
class MatrixMarketTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static std::atomic<int> counter{0};
    dir_ = fs::temp_directory_path() /
           ("covprop_mm_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  std::string WriteText(const std::string& name, const std::string& text) const {
    const std::string path = (dir_ / name).string();
    std::ofstream out(path, std::ios::binary);
    out << text;
    return path;
  }

  std::vector<std::string> Listing(const fs::path& dir) const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }

  fs::path dir_;
};

std::string DataFile(const std::string& name) {
  return std::string(COVPROP_TEST_DATA_DIR) + "/mm/" + name;
}

Matrix FromRows(Eigen::Index rows, Eigen::Index cols, std::initializer_list<double> values) {
  Matrix M(rows, cols);
  auto it = values.begin();
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) M(i, j) = *it++;
  return M;
}

/// Bitwise equality (tells -0.0 from 0.0, and any last-bit difference).
void ExpectBitwiseEqual(const Matrix& A, const Matrix& B) {
  ASSERT_EQ(A.rows(), B.rows());
  ASSERT_EQ(A.cols(), B.cols());
  for (Eigen::Index j = 0; j < A.cols(); ++j)
    for (Eigen::Index i = 0; i < A.rows(); ++i)
      EXPECT_EQ(std::bit_cast<std::uint64_t>(A(i, j)), std::bit_cast<std::uint64_t>(B(i, j)))
          << "at (" << i << "," << j << "): " << A(i, j) << " vs " << B(i, j);
}

// ---------------------------------------------------------------- writer and round trips

TEST_F(MatrixMarketTest, RoundTripIsBitwiseExact) {
  std::mt19937_64 rng(20240611);
  std::normal_distribution<double> normal;
  std::uniform_int_distribution<int> expo(-300, 300);
  Matrix M(9, 7);
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i) M(i, j) = normal(rng) * std::pow(10.0, expo(rng));
  const double specials[] = {-0.0,
                             0.0,
                             std::numeric_limits<double>::denorm_min(),
                             -std::numeric_limits<double>::denorm_min(),
                             std::numeric_limits<double>::min(),
                             std::numeric_limits<double>::max(),
                             -std::numeric_limits<double>::max(),
                             std::nextafter(1.0, 2.0),
                             0.1,
                             1.0 / 3.0,
                             -2.2250738585072009e-308,  // largest subnormal, negated
                             123456789012345678.0};
  for (std::size_t k = 0; k < std::size(specials); ++k)
    M(static_cast<Eigen::Index>(k % 9), static_cast<Eigen::Index>(k / 9)) = specials[k];

  const std::string path = (dir_ / "M.mtx").string();
  WriteMatrixMarket(path, M);
  ExpectBitwiseEqual(ReadMatrixMarket(path), M);

  std::stringstream ss;
  WriteMatrixMarket(ss, M);
  ExpectBitwiseEqual(ReadMatrixMarket(ss, "stream"), M);
}

TEST_F(MatrixMarketTest, WriterFormatIsArrayColumnMajorWith17Digits) {
  const Matrix M = FromRows(2, 2, {1.0, 0.1, -3.0, 4.5});
  std::ostringstream out;
  WriteMatrixMarket(out, M);
  EXPECT_EQ(out.str(),
            "%%MatrixMarket matrix array real general\n"
            "2 2\n"
            "1\n"
            "-3\n"
            "0.10000000000000001\n"
            "4.5\n");
}

TEST_F(MatrixMarketTest, EmptyMatricesRoundTrip) {
  for (const auto& [r, c] : {std::pair{0, 0}, std::pair{0, 3}, std::pair{4, 0}}) {
    const std::string path = (dir_ / "empty.mtx").string();
    WriteMatrixMarket(path, Matrix(r, c));
    const Matrix back = ReadMatrixMarket(path);
    EXPECT_EQ(back.rows(), r);
    EXPECT_EQ(back.cols(), c);
  }
}

TEST_F(MatrixMarketTest, WriteOverwritesAndLeavesNoTemporaryFile) {
  const std::string path = (dir_ / "P.mtx").string();
  WriteMatrixMarket(path, Matrix::Constant(3, 3, 7.0));
  WriteMatrixMarket(path, Matrix::Identity(2, 2));
  EXPECT_EQ(Listing(dir_), std::vector<std::string>{"P.mtx"});
  EXPECT_EQ(ReadMatrixMarket(path), Matrix::Identity(2, 2));
}

TEST_F(MatrixMarketTest, WriteToMissingDirectoryThrowsAndLeavesNothing) {
  const fs::path missing = dir_ / "no_such_dir";
  const std::string path = (missing / "P.mtx").string();
  try {
    WriteMatrixMarket(path, Matrix::Identity(2, 2));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_EQ(e.file(), path);
  }
  EXPECT_FALSE(fs::exists(missing));
  EXPECT_TRUE(Listing(dir_).empty());
}

TEST_F(MatrixMarketTest, WriteOntoDirectoryThrowsAndLeavesNoTemporaryFile) {
  fs::create_directory(dir_ / "sub");
  const std::string path = (dir_ / "sub").string();
  try {
    WriteMatrixMarket(path, Matrix::Identity(2, 2));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": cannot write", 0), 0u) << e.what();
  }
  // The temporary file was written and then removed when the rename failed.
  EXPECT_EQ(Listing(dir_), std::vector<std::string>{"sub"});
  EXPECT_TRUE(fs::is_empty(dir_ / "sub"));
}

TEST_F(MatrixMarketTest, WriteToFailedStreamThrows) {
  std::ostringstream out;
  out.setstate(std::ios::badbit);
  EXPECT_THROW(WriteMatrixMarket(out, Matrix::Identity(2, 2)), InputError);
}

TEST_F(MatrixMarketTest, WriteToDeviceWritesInPlace) {
  // Devices and pipes cannot be renamed over; they are written directly (e.g. -o /dev/stdout).
  EXPECT_NO_THROW(WriteMatrixMarket("/dev/null", Matrix::Identity(3, 3)));
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

// ---------------------------------------------------------------- accepted layouts

TEST_F(MatrixMarketTest, CoordinateGeneral) {
  const std::string path = WriteText("a.mtx",
                                     "%%MatrixMarket matrix coordinate real general\n"
                                     "3 4 5\n"
                                     "1 1 1.5\n"
                                     "3 1 -2\n"
                                     "2 2 3e2\n"
                                     "1 4 .25\n"
                                     "3 4 -7.\n");
  const Matrix expected = FromRows(3, 4,
                                   {1.5, 0, 0, 0.25,  //
                                    0, 300, 0, 0,     //
                                    -2, 0, 0, -7});
  EXPECT_EQ(ReadMatrixMarket(path), expected);
}

TEST_F(MatrixMarketTest, CoordinateSymmetricIsMirrored) {
  const std::string path = WriteText("s.mtx",
                                     "%%MatrixMarket matrix coordinate real symmetric\n"
                                     "3 3 4\n"
                                     "1 1 4\n"
                                     "2 1 -1\n"
                                     "3 2 2.5\n"
                                     "3 3 9\n");
  const Matrix expected = FromRows(3, 3,
                                   {4, -1, 0,    //
                                    -1, 0, 2.5,  //
                                    0, 2.5, 9});
  EXPECT_EQ(ReadMatrixMarket(path), expected);
}

TEST_F(MatrixMarketTest, ArrayGeneralIsColumnMajor) {
  const std::string path = WriteText("g.mtx",
                                     "%%MatrixMarket matrix array real general\n"
                                     "2 3\n1\n2\n3\n4\n5\n6\n");
  EXPECT_EQ(ReadMatrixMarket(path), FromRows(2, 3, {1, 3, 5, 2, 4, 6}));
}

TEST_F(MatrixMarketTest, ArraySymmetricHoldsLowerTriangleByColumns) {
  // Columns of the lower triangle: (1,2,3), (4,5), (6).
  const std::string path = WriteText("as.mtx",
                                     "%%MatrixMarket matrix array real symmetric\n"
                                     "3 3\n1\n2\n3\n4\n5\n6\n");
  EXPECT_EQ(ReadMatrixMarket(path), FromRows(3, 3,
                                             {1, 2, 3,  //
                                              2, 4, 5,  //
                                              3, 5, 6}));
}

// scipy.io.mmwrite writes an antisymmetric matrix with this header and the strictly lower
// triangle; the reader mirrors it with the opposite sign (zero diagonal).
TEST_F(MatrixMarketTest, SkewSymmetricIsMirroredWithOppositeSign) {
  const Matrix expected = FromRows(3, 3,
                                   {0, -1, -2.5,  //
                                    1, 0, 3,      //
                                    2.5, -3, 0});
  const std::string coord = WriteText("k.mtx",
                                      "%%MatrixMarket matrix coordinate real skew-symmetric\n"
                                      "3 3 3\n2 1 1\n3 1 2.5\n3 2 -3\n");
  EXPECT_EQ(ReadMatrixMarket(coord), expected);
  EXPECT_EQ(Matrix(ReadMatrixMarketSparse(coord)), expected);
  // Array storage: the strictly lower triangle by columns, n (n - 1) / 2 values.
  const std::string array = WriteText("ka.mtx",
                                      "%%MatrixMarket matrix array real skew-symmetric\n"
                                      "3 3\n1\n2.5\n-3\n");
  EXPECT_EQ(ReadMatrixMarket(array), expected);
  EXPECT_EQ(Matrix(ReadMatrixMarketSparse(array)), expected);
  EXPECT_EQ(ReadMatrixMarket(array) + ReadMatrixMarket(array).transpose(), Matrix::Zero(3, 3));
  // A 1 x 1 skew-symmetric array has no stored value: the zero matrix.
  const std::string one = WriteText("k1.mtx",
                                    "%%MatrixMarket matrix array real skew-symmetric\n1 1\n");
  EXPECT_EQ(ReadMatrixMarket(one), Matrix::Zero(1, 1));
}

// For real data, hermitian is symmetric: the lower triangle mirrored with the same sign.
TEST_F(MatrixMarketTest, HermitianRealIsSymmetric) {
  const std::string coord = WriteText("h.mtx",
                                      "%%MatrixMarket matrix coordinate real hermitian\n"
                                      "2 2 3\n1 1 4\n2 1 -1\n2 2 9\n");
  const Matrix expected = FromRows(2, 2, {4, -1, -1, 9});
  EXPECT_EQ(ReadMatrixMarket(coord), expected);
  EXPECT_EQ(Matrix(ReadMatrixMarketSparse(coord)), expected);
  const std::string array = WriteText("ha.mtx",
                                      "%%MatrixMarket matrix array real hermitian\n2 2\n4\n-1\n9\n");
  EXPECT_EQ(ReadMatrixMarket(array), expected);
}

TEST_F(MatrixMarketTest, IntegerFieldReadAsReal) {
  const std::string path = WriteText("i.mtx",
                                     "%%MatrixMarket matrix coordinate integer general\n"
                                     "2 2 3\n"
                                     "1 1 -3\n"
                                     "2 1 +7\n"
                                     "2 2 12345678901234\n");
  EXPECT_EQ(ReadMatrixMarket(path), FromRows(2, 2, {-3, 0, 7, 12345678901234.0}));
  const std::string arr = WriteText("ia.mtx",
                                    "%%MatrixMarket matrix array integer symmetric\n"
                                    "2 2\n1\n-2\n3\n");
  EXPECT_EQ(ReadMatrixMarket(arr), FromRows(2, 2, {1, -2, -2, 3}));
}

TEST_F(MatrixMarketTest, DoubleFieldKeywordAccepted) {
  const std::string path =
      WriteText("d.mtx", "%%MatrixMarket matrix array double general\n1 1\n2.5\n");
  EXPECT_EQ(ReadMatrixMarket(path), Matrix::Constant(1, 1, 2.5));
}

TEST_F(MatrixMarketTest, DuplicateCoordinateEntriesAreSummed) {
  const std::string path = WriteText("dup.mtx",
                                     "%%MatrixMarket matrix coordinate real general\n"
                                     "2 2 4\n1 2 1.5\n2 1 1\n1 2 2.25\n1 2 -0.5\n");
  EXPECT_EQ(ReadMatrixMarket(path), FromRows(2, 2, {0, 3.25, 1, 0}));
  const std::string sym = WriteText("dups.mtx",
                                    "%%MatrixMarket matrix coordinate real symmetric\n"
                                    "2 2 3\n2 1 1\n2 1 2\n2 2 5\n");
  EXPECT_EQ(ReadMatrixMarket(sym), FromRows(2, 2, {0, 3, 3, 5}));
}

TEST_F(MatrixMarketTest, CommentsBlankLinesCrlfCaseAndWhitespace) {
  const std::string text =
      "\xEF\xBB\xBF"  // UTF-8 byte-order mark, as some editors write
      "%%matrixmarket MATRIX Coordinate REAL Symmetric   \r\n"
      "% a comment\r\n"
      "\r\n"
      "   \t \r\n"
      "%another comment\r\n"
      "  3\t3   3  \r\n"
      "\r\n"
      "% comment among the data\r\n"
      "1 1 2.0\t \r\n"
      "\t3   1\t-1e-3\r\n"
      "\r\n"
      "3 3 +4\r\n"
      "% trailing comment\r\n"
      "\r\n";
  const std::string path = WriteText("crlf.mtx", text);
  EXPECT_EQ(ReadMatrixMarket(path), FromRows(3, 3,
                                             {2, 0, -1e-3,  //
                                              0, 0, 0,      //
                                              -1e-3, 0, 4}));
  // No final newline.
  const std::string last =
      WriteText("nofinal.mtx", "%%MatrixMarket matrix array real general\n1 2\n1\n2");
  EXPECT_EQ(ReadMatrixMarket(last), FromRows(1, 2, {1, 2}));
}

TEST_F(MatrixMarketTest, UnderflowReadsAsSignedZero) {
  const std::string path = WriteText("u.mtx",
                                     "%%MatrixMarket matrix array real general\n2 1\n1e-999\n"
                                     "-1.5e-400\n");
  const Matrix M = ReadMatrixMarket(path);
  EXPECT_EQ(std::bit_cast<std::uint64_t>(M(0, 0)), std::bit_cast<std::uint64_t>(0.0));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(M(1, 0)), std::bit_cast<std::uint64_t>(-0.0));
}

TEST_F(MatrixMarketTest, SparseReaderEqualsDenseReader) {
  const std::vector<std::string> texts = {
      "%%MatrixMarket matrix coordinate real general\n3 4 5\n1 1 1.5\n3 1 -2\n2 2 3e2\n"
      "1 4 .25\n3 4 -7.\n",
      "%%MatrixMarket matrix coordinate real symmetric\n3 3 4\n1 1 4\n2 1 -1\n3 2 2.5\n3 3 9\n",
      "%%MatrixMarket matrix coordinate real general\n2 2 4\n1 2 1.5\n2 1 1\n1 2 2.25\n1 2 -0.5\n",
      "%%MatrixMarket matrix array real general\n2 3\n1\n0\n3\n4\n0\n6\n",
      "%%MatrixMarket matrix array real symmetric\n3 3\n1\n0\n3\n4\n5\n0\n",
  };
  for (std::size_t k = 0; k < texts.size(); ++k) {
    SCOPED_TRACE(texts[k]);
    const std::string path = WriteText("sp" + std::to_string(k) + ".mtx", texts[k]);
    const Matrix dense = ReadMatrixMarket(path);
    const Eigen::SparseMatrix<double> sparse = ReadMatrixMarketSparse(path);
    EXPECT_TRUE(sparse.isCompressed());
    EXPECT_EQ(Matrix(sparse), dense);
    std::istringstream in(texts[k]);
    EXPECT_EQ(Matrix(ReadMatrixMarketSparse(in, "stream")), dense);
  }
  // Array files keep only their nonzeros in sparse form.
  const std::string arr = WriteText("nz.mtx",
                                    "%%MatrixMarket matrix array real general\n2 3\n1\n0\n3\n4\n"
                                    "0\n6\n");
  EXPECT_EQ(ReadMatrixMarketSparse(arr).nonZeros(), 4);
}

TEST_F(MatrixMarketTest, ShuffledEntriesWithDuplicatesMatchAReferenceSum) {
  // Random coordinate files (entries in random order, many duplicates, both storages) against
  // a sum built here entry by entry.
  std::mt19937_64 rng(7);
  for (const bool sym : {false, true}) {
    const int rows = 13;
    const int cols = sym ? 13 : 9;
    std::uniform_int_distribution<int> ri(0, rows - 1);
    std::uniform_int_distribution<int> ci(0, cols - 1);
    std::uniform_int_distribution<int> small(-50, 50);
    Matrix reference = Matrix::Zero(rows, cols);
    std::string body;
    const int count = 400;
    for (int k = 0; k < count; ++k) {
      int r = ri(rng);
      int c = ci(rng);
      if (sym && c > r) std::swap(r, c);
      const double v = small(rng) / 4.0;  // sums of quarters are exact in any order
      reference(r, c) += v;
      if (sym && r != c) reference(c, r) += v;
      body += std::to_string(r + 1) + " " + std::to_string(c + 1) + " " + std::to_string(v) + "\n";
    }
    const std::string text = std::string("%%MatrixMarket matrix coordinate real ") +
                             (sym ? "symmetric" : "general") + "\n" + std::to_string(rows) + " " +
                             std::to_string(cols) + " " + std::to_string(count) + "\n" + body;
    const std::string path = WriteText(sym ? "shuffled_sym.mtx" : "shuffled.mtx", text);
    EXPECT_EQ(ReadMatrixMarket(path), reference);
    const Eigen::SparseMatrix<double> S = ReadMatrixMarketSparse(path);
    EXPECT_EQ(Matrix(S), reference);
    // Compressed, one stored entry per position, rows strictly increasing in every column.
    EXPECT_TRUE(S.isCompressed());
    EXPECT_LE(S.nonZeros(), static_cast<Eigen::Index>(rows) * cols);
    for (Eigen::Index j = 0; j < S.outerSize(); ++j) {
      for (auto k = S.outerIndexPtr()[j] + 1; k < S.outerIndexPtr()[j + 1]; ++k) {
        EXPECT_LT(S.innerIndexPtr()[k - 1], S.innerIndexPtr()[k]);
      }
    }
  }
}

TEST_F(MatrixMarketTest, RealBuildingModel) {
  // SLICOT "build" benchmark (see tests/data/mm/README.md): A 48x48 coordinate general,
  // B 48x1 and C 1x48 arrays, E the identity in coordinate symmetric storage.
  const Matrix A = ReadMatrixMarket(DataFile("build_A.mtx"));
  const Matrix B = ReadMatrixMarket(DataFile("build_B.mtx"));
  const Matrix C = ReadMatrixMarket(DataFile("build_C.mtx"));
  const Matrix E = ReadMatrixMarket(DataFile("build_E.mtx"));
  ASSERT_EQ(A.rows(), 48);
  ASSERT_EQ(A.cols(), 48);
  ASSERT_EQ(B.rows(), 48);
  ASSERT_EQ(B.cols(), 1);
  ASSERT_EQ(C.rows(), 1);
  ASSERT_EQ(C.cols(), 48);
  EXPECT_EQ(E, Matrix::Identity(48, 48));
  // Entries as printed in the files.
  EXPECT_EQ(A(24, 0), -606.1640460210929);
  EXPECT_EQ(A(25, 0), 33.51001917545541);
  EXPECT_EQ(A(47, 47), -5.188448853349926);  // last line, which has no final newline
  EXPECT_EQ(B(24, 0), 0.01369675386933297);
  EXPECT_EQ(B.cwiseAbs().sum(), 0.01369675386933297);
  EXPECT_EQ(C(0, 24), 1.0);
  EXPECT_EQ(C.cwiseAbs().sum(), 1.0);
  // A is not symmetric (it is a second-order model in first-order form) but it is stable.
  EXPECT_GT((A - A.transpose()).norm(), 1.0);
  const Eigen::VectorXcd lambda = A.eigenvalues();
  EXPECT_LT(lambda.real().maxCoeff(), 0.0);

  const Eigen::SparseMatrix<double> As = ReadMatrixMarketSparse(DataFile("build_A.mtx"));
  EXPECT_EQ(As.nonZeros(), 1176);  // the size line's count; the file has no duplicates
  EXPECT_EQ(Matrix(As), A);
  const Eigen::SparseMatrix<double> Es = ReadMatrixMarketSparse(DataFile("build_E.mtx"));
  EXPECT_EQ(Es.nonZeros(), 48);
  EXPECT_EQ(Matrix(Es), E);
}

TEST_F(MatrixMarketTest, DenseLimitIsConfigurable) {
  const std::string path = WriteText("l.mtx",
                                     "%%MatrixMarket matrix array real general\n3 3\n"
                                     "1\n2\n3\n4\n5\n6\n7\n8\n9\n");
  MatrixMarketLimits limits;
  limits.max_dense_entries = 9;
  EXPECT_EQ(ReadMatrixMarket(path, limits).rows(), 3);
  limits.max_dense_entries = 8;
  try {
    ReadMatrixMarket(path, limits);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":2: "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("max_dense_entries"), std::string::npos) << e.what();
  }
  limits = {};
  limits.max_dimension = 2;
  EXPECT_THROW(ReadMatrixMarket(path, limits), InputError);
  limits = {};
  limits.max_sparse_dimension = 2;
  EXPECT_THROW(ReadMatrixMarketSparse(path, limits), InputError);
}

// ---------------------------------------------------------------- refused inputs

enum class Reader { kDense, kSparse, kBoth };

struct BadCase {
  const char* name;
  std::string text;
  long line;            // expected 1-based line; 0 when no line applies
  const char* keyword;  // part of the problem description
  Reader reader = Reader::kBoth;
};

const char* const kCoordHead = "%%MatrixMarket matrix coordinate real general\n";
const char* const kSymHead = "%%MatrixMarket matrix coordinate real symmetric\n";
const char* const kArrayHead = "%%MatrixMarket matrix array real general\n";

std::vector<BadCase> BadCases() {
  const std::string c = kCoordHead;
  const std::string s = kSymHead;
  const std::string a = kArrayHead;
  return {
      // Banner.
      {"empty", "", 0, "empty"},
      {"no banner", "3 3 1\n1 1 1\n", 1, "banner"},
      {"one percent", "%MatrixMarket matrix coordinate real general\n1 1 0\n", 1, "banner"},
      {"short banner", "%%MatrixMarket matrix coordinate real\n1 1 0\n", 1, "banner"},
      {"long banner", "%%MatrixMarket matrix coordinate real general extra\n1 1 0\n", 1, "banner"},
      {"complex", "%%MatrixMarket matrix coordinate complex general\n1 1 1\n1 1 1 0\n", 1,
       "field 'complex' is not supported"},
      {"complex hermitian", "%%MatrixMarket matrix coordinate complex hermitian\n1 1 1\n1 1 1 0\n",
       1, "field 'complex' is not supported"},
      {"pattern", "%%MatrixMarket matrix coordinate pattern general\n1 1 1\n1 1\n", 1,
       "field 'pattern' is not supported"},
      {"skew diagonal entry", "%%MatrixMarket matrix coordinate real skew-symmetric\n2 2 1\n1 1 1\n",
       3, "on or above the diagonal in a skew-symmetric matrix"},
      {"skew upper entry", "%%MatrixMarket matrix coordinate real skew-symmetric\n2 2 1\n1 2 1\n",
       3, "on or above the diagonal in a skew-symmetric matrix"},
      {"skew not square", "%%MatrixMarket matrix array real skew-symmetric\n2 3\n1\n", 2,
       "skew-symmetric matrix must be square"},
      {"skew array too many", "%%MatrixMarket matrix array real skew-symmetric\n2 2\n1\n2\n", 4,
       "too many entries"},
      {"skew array truncated", "%%MatrixMarket matrix array real skew-symmetric\n3 3\n1\n2\n", 4,
       "truncated: expected 3 entries, found 2"},
      {"unknown object", "%%MatrixMarket vector coordinate real general\n1 1 0\n", 1,
       "unknown object 'vector'"},
      {"unknown format", "%%MatrixMarket matrix dense real general\n1 1\n1\n", 1,
       "unknown format 'dense'"},
      {"unknown field", "%%MatrixMarket matrix array float general\n1 1\n1\n", 1,
       "unknown field 'float'"},
      {"unknown symmetry", "%%MatrixMarket matrix array real lower\n1 1\n1\n", 1,
       "unknown symmetry 'lower'"},
      // Size line.
      {"missing size line", c + "% only comments\n\n", 3, "missing size line"},
      {"size not integer", c + "3 x 3\n", 2, "not a whole number"},
      {"size real", c + "3.0 3 1\n1 1 1\n", 2, "not a whole number"},
      {"size exponent", c + "1e9 1e9 3\n", 2, "not a whole number"},
      {"size negative", c + "-3 3 1\n1 1 1\n", 2, "negative"},
      {"size negative nnz", c + "3 3 -1\n", 2, "negative"},
      {"size extra token", c + "3 3 1 7\n1 1 1\n", 2, "expected 3 whole numbers"},
      {"size too few", c + "%\n3 3\n1 1 1\n", 3, "expected 3 whole numbers"},
      {"array size extra", a + "3 3 9\n", 2, "expected 2 whole numbers"},
      {"size overflow", c + "99999999999999999999 3 1\n1 1 1\n", 2, "too large"},
      {"dimension limit", c + "3000000000 1 0\n", 2, "exceeds the limit"},
      {"symmetric not square", s + "3 4 1\n1 1 1\n", 2, "square"},
      {"array symmetric not square", "%%MatrixMarket matrix array real symmetric\n2 3\n1\n", 2,
       "square"},
      // Absurd headers fail fast at the size line, with only three entries present.
      {"absurd dense coordinate", c + "1000000000 1000000000 3\n1 1 1\n2 2 2\n3 3 3\n", 2,
       "max_dense_entries", Reader::kDense},
      {"absurd dense array", a + "1000000000 1000000000\n1\n2\n3\n", 2, "max_dense_entries",
       Reader::kDense},
      {"absurd sparse coordinate", c + "1000000000 1000000000 3\n1 1 1\n2 2 2\n3 3 3\n", 2,
       "max_sparse_dimension", Reader::kSparse},
      {"absurd nnz", c + "10 10 2000000000\n1 1 1\n", 3,
       "truncated: expected 2000000000 entries, found 1"},
      {"absurd array count", a + "40000 40000\n1\n2\n3\n", 5,
       "truncated: expected 1600000000 entries, found 3", Reader::kSparse},
      // Numbers.
      {"trailing garbage", c + "2 2 1\n1 1 1.5abc\n", 3, "'1.5abc' is not a number"},
      {"word", c + "2 2 1\n\n1 1 abc\n", 4, "'abc' is not a number"},
      {"hex", c + "2 2 1\n1 1 0x\n", 3, "'0x' is not a number"},
      {"bare exponent", c + "2 2 1\n1 1 1e\n", 3, "is not a number"},
      {"comma", c + "2 2 1\n1 1 1,5\n", 3, "is not a number"},
      {"double sign", c + "2 2 1\n1 1 +-1\n", 3, "is not a number"},
      {"lone sign", a + "1 1\n-\n", 3, "is not a number"},
      {"fortran exponent", a + "1 1\n1.0D+00\n", 3, "is not a number"},
      {"nan", c + "2 2 1\n1 1 nan\n", 3, "non-finite entry"},
      {"NaN payload", a + "1 1\nNaN(42)\n", 3, "non-finite entry"},
      {"inf", c + "2 2 1\n1 1 inf\n", 3, "non-finite entry"},
      {"minus Infinity", a + "2 1\n1\n-Infinity\n", 4, "non-finite entry"},
      {"INF", a + "1 1\nINF\n", 3, "non-finite entry"},
      {"overflow", c + "2 2 2\n1 1 1\n2 2 1e999\n", 4, "non-finite entry"},
      {"negative overflow", a + "1 1\n-123.4e400\n", 3, "non-finite entry"},
      {"sum overflows", c + "2 2 2\n1 1 1e308\n1 1 1e308\n", 0, "non-finite entry"},
      {"integer field real value", "%%MatrixMarket matrix array integer general\n1 1\n1.5\n", 3,
       "not an integer"},
      // Indices and field counts.
      {"row zero", c + "3 3 1\n0 1 1\n", 3, "row index 0 out of range 1..3"},
      {"row too big", c + "3 3 1\n4 1 1\n", 3, "row index 4 out of range 1..3"},
      {"column too big", c + "3 2 1\n1 5 1\n", 3, "column index 5 out of range 1..2"},
      {"negative index", c + "3 3 1\n-1 1 1\n", 3, "row index -1 out of range"},
      {"huge index", c + "3 3 1\n1 99999999999999999999 1\n", 3, "column index"},
      {"real index", c + "3 3 1\n1.0 1 1\n", 3, "row index '1.0' is not a whole number"},
      {"too few fields", c + "3 3 1\n1 1\n", 3, "expected 3 fields"},
      {"too many fields", c + "3 3 1\n1 1 1 1\n", 3, "expected 3 fields"},
      {"array two values", a + "2 1\n1 2\n", 3, "expected 1 value"},
      {"above diagonal", s + "3 3 2\n1 1 1\n1 2 5\n", 4, "above the diagonal"},
      // Entry counts.
      {"truncated coordinate", c + "3 3 3\n1 1 1\n2 2 2\n", 4,
       "truncated: expected 3 entries, found 2"},
      {"truncated coordinate with comments", c + "3 3 3\n1 1 1\n% c\n\n", 5,
       "truncated: expected 3 entries, found 1"},
      {"truncated array", a + "2 2\n1\n2\n3\n", 5, "truncated: expected 4 entries, found 3"},
      {"truncated symmetric array", "%%MatrixMarket matrix array real symmetric\n3 3\n1\n2\n", 4,
       "truncated: expected 6 entries, found 2"},
      {"too many coordinate", c + "3 3 1\n1 1 1\n\n2 2 2\n", 5, "too many entries"},
      {"too many array", a + "1 2\n1\n2\n3\n", 5, "too many entries"},
  };
}

void ExpectInputError(const std::function<void()>& read, const std::string& file, long line,
                      const std::string& keyword) {
  try {
    read();
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    const std::string what = e.what();
    const std::string where = line > 0 ? file + ":" + std::to_string(line) + ": " : file + ": ";
    EXPECT_EQ(what.rfind(where, 0), 0u)
        << "message does not start with '" << where << "': " << what;
    EXPECT_NE(what.find(keyword), std::string::npos) << "missing '" << keyword << "': " << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << "not one line: " << what;
    EXPECT_EQ(e.file(), file);
    EXPECT_EQ(e.line(), line);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
}

TEST_F(MatrixMarketTest, EveryMalformedInputIsAnInputErrorNamingFileLineAndProblem) {
  const std::vector<BadCase> cases = BadCases();
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const BadCase& bc = cases[k];
    SCOPED_TRACE(bc.name);
    const std::string path = WriteText("bad" + std::to_string(k) + ".mtx", bc.text);
    if (bc.reader != Reader::kSparse) {
      ExpectInputError([&] { ReadMatrixMarket(path); }, path, bc.line, bc.keyword);
      ExpectInputError(
          [&] {
            std::istringstream in(bc.text);
            ReadMatrixMarket(in, "<stdin>");
          },
          "<stdin>", bc.line, bc.keyword);
    }
    if (bc.reader != Reader::kDense) {
      ExpectInputError([&] { ReadMatrixMarketSparse(path); }, path, bc.line, bc.keyword);
    }
  }
}

TEST_F(MatrixMarketTest, CrlfErrorsStillNameTheLine) {
  const std::string path = WriteText("crlfbad.mtx",
                                     "%%MatrixMarket matrix coordinate real general\r\n"
                                     "% c\r\n2 2 1\r\n\r\n1 3 1\r\n");
  ExpectInputError([&] { ReadMatrixMarket(path); }, path, 5, "column index 3 out of range");
}

TEST_F(MatrixMarketTest, ControlBytesInTheInputKeepTheMessageOneLine) {
  const std::string path = WriteText("ctl.mtx", std::string(kArrayHead) +
                                                    "1 1\n1\x01\x02\x7f"
                                                    "5\n");
  ExpectInputError([&] { ReadMatrixMarket(path); }, path, 3, "is not a number");
}

TEST_F(MatrixMarketTest, UnreadablePathsAreInputErrors) {
  const std::string missing = (dir_ / "missing.mtx").string();
  ExpectInputError([&] { ReadMatrixMarket(missing); }, missing, 0, "cannot open");
  ExpectInputError([&] { ReadMatrixMarketSparse(missing); }, missing, 0, "cannot open");
  const std::string dir = dir_.string();
  ExpectInputError([&] { ReadMatrixMarket(dir); }, dir, 0, "directory");
  ExpectInputError([&] { ReadMatrixMarketSparse(dir); }, dir, 0, "directory");
  std::ifstream failed(missing);
  ExpectInputError([&] { ReadMatrixMarket(failed, missing); }, missing, 0, "cannot read");
  const std::string bom_only = WriteText("bom.mtx", "\xEF\xBB\xBF");
  ExpectInputError([&] { ReadMatrixMarket(bom_only); }, bom_only, 0, "empty");
}

}  // namespace
}  // namespace covprop
