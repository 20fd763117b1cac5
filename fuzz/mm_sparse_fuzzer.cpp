/// \file
/// libFuzzer target: the sparse Matrix Market reader (covprop::ReadMatrixMarketSparse).
///
/// Properties: returns or throws covprop::InputError only; a returned matrix is compressed, has
/// in-range sorted row indices, only finite values, and respects the limits; when the dense
/// reader (same limits) accepts the same text, both agree on the size and, where no value
/// came from summing duplicates near overflow, on every entry to rounding.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include <Eigen/SparseCore>

#include "covprop/core/error.hpp"
#include "covprop/core/matrix_market.hpp"
#include "fuzz_common.hpp"

namespace {
// Largest magnitude, 0 for an empty matrix (Eigen's maxCoeff asserts on empty ones).
double MaxAbs(const covprop::Matrix& m) { return m.size() ? m.cwiseAbs().maxCoeff() : 0.0; }
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  covprop::MatrixMarketLimits limits;
  limits.max_dense_entries = 1 << 16;
  limits.max_dimension = 1 << 20;
  limits.max_sparse_dimension = 1 << 16;
  const std::string text(reinterpret_cast<const char*>(data), size);
  Eigen::SparseMatrix<double> s;
  try {
    std::istringstream in(text);
    s = covprop::ReadMatrixMarketSparse(in, "fuzz.mtx", limits);
  } catch (const covprop::InputError& e) {
    const std::string what = e.what();
    COVPROP_FUZZ_CHECK(what.find('\n') == std::string::npos, "error message is one line");
    return 0;
  }
  COVPROP_FUZZ_CHECK(s.isCompressed(), "result is compressed");
  COVPROP_FUZZ_CHECK(s.rows() <= limits.max_sparse_dimension &&
                         s.cols() <= limits.max_sparse_dimension,
                     "sparse limit respected");
  for (int j = 0; j < s.outerSize(); ++j) {
    int previous = -1;
    for (Eigen::SparseMatrix<double>::InnerIterator it(s, j); it; ++it) {
      COVPROP_FUZZ_CHECK(it.row() >= 0 && it.row() < s.rows(), "row index in range");
      COVPROP_FUZZ_CHECK(it.row() > previous, "row indices sorted and unique");
      COVPROP_FUZZ_CHECK(std::isfinite(it.value()), "only finite values");
      previous = static_cast<int>(it.row());
    }
  }

  // Cross-check with the dense reader when it can hold the matrix.
  if (static_cast<long long>(s.rows()) * s.cols() > limits.max_dense_entries) return 0;
  covprop::Matrix d;
  try {
    std::istringstream in(text);
    d = covprop::ReadMatrixMarket(in, "fuzz.mtx", limits);
  } catch (const covprop::InputError&) {
    // Summing duplicates in another order may overflow in one reader only; nothing else may
    // make them disagree.
    const covprop::Matrix sd(s);
    COVPROP_FUZZ_CHECK(MaxAbs(sd) > 1e300, "dense reader refused what sparse read");
    return 0;
  }
  COVPROP_FUZZ_CHECK(d.rows() == s.rows() && d.cols() == s.cols(), "dense and sparse sizes agree");
  const covprop::Matrix sd(s);
  // Duplicates may be summed in another order: agree to rounding of the largest magnitude.
  const double scale = std::max(MaxAbs(sd), MaxAbs(d));
  if (scale < 1e300 && d.size() > 0) {
    COVPROP_FUZZ_CHECK(MaxAbs(sd - d) <= 1e-12 * scale || scale == 0.0,
                       "dense and sparse values agree");
  }
  return 0;
}
