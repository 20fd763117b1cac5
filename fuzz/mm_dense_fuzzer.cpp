/// \file
/// libFuzzer target: the dense Matrix Market reader (covprop::ReadMatrixMarket, stream form).
///
/// Properties checked on every input, beyond "no crash, no sanitizer report, no leak":
/// - it either returns a matrix or throws covprop::InputError (any other exception is a bug);
/// - a returned matrix respects the limits and has only finite entries (the reader's contract);
/// - writing it back with WriteMatrixMarket and reading that again gives the same matrix,
///   bit for bit (17 significant digits round-trip every finite double).
/// Small limits keep legal-but-huge headers from turning into allocation reports: the reader's
/// limit logic is what is under test, not the machine's memory.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>

#include "covprop/core/error.hpp"
#include "covprop/core/matrix_market.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  covprop::MatrixMarketLimits limits;
  limits.max_dense_entries = 1 << 16;
  limits.max_dimension = 1 << 20;
  limits.max_sparse_dimension = 1 << 16;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  covprop::Matrix m;
  try {
    m = covprop::ReadMatrixMarket(in, "fuzz.mtx", limits);
  } catch (const covprop::InputError& e) {
    // Every rejection is one line naming the source.
    const std::string what = e.what();
    COVPROP_FUZZ_CHECK(what.find('\n') == std::string::npos, "error message is one line");
    COVPROP_FUZZ_CHECK(what.rfind("fuzz.mtx", 0) == 0, "error message names the file");
    return 0;
  }
  COVPROP_FUZZ_CHECK(m.rows() >= 0 && m.cols() >= 0, "non-negative size");
  COVPROP_FUZZ_CHECK(m.size() <= limits.max_dense_entries, "dense limit respected");
  COVPROP_FUZZ_CHECK(m.allFinite(), "only finite entries are returned");

  std::ostringstream out;
  covprop::WriteMatrixMarket(out, m);
  std::istringstream back(out.str());
  const covprop::Matrix again = covprop::ReadMatrixMarket(back, "roundtrip.mtx", limits);
  COVPROP_FUZZ_CHECK(again.rows() == m.rows() && again.cols() == m.cols(), "round-trip size");
  COVPROP_FUZZ_CHECK(m.size() == 0 || std::memcmp(again.data(), m.data(),
                                                  sizeof(double) * m.size()) == 0,
                     "round-trip is bit-exact");
  return 0;
}
