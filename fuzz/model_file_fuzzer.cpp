/// \file
/// libFuzzer target: the YAML model loader (covprop::LoadModelString).
///
/// Properties: it returns a model or throws covprop::InputError with a one-line message (the
/// loader's contract: "FILE:LINE: key 'x': problem"); anything else (another exception, a
/// crash, a sanitizer report, a leak) is a bug. A returned model is complete and consistent:
/// LinearModel::Validate() passes, P0 is n x n, symmetric and finite, the per-state units list
/// has n entries, and the blocks tile [0, n).

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "covprop/core/error.hpp"
#include "covprop/models/model_file.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Very large documents only slow the fuzzer down; the parser's limits are not under test.
  if (size > 64 * 1024) return 0;
  const std::string text(reinterpret_cast<const char*>(data), size);
  covprop::LoadedModel loaded;
  try {
    loaded = covprop::LoadModelString(text, "fuzz.yaml");
  } catch (const covprop::InputError& e) {
    const std::string what = e.what();
    COVPROP_FUZZ_CHECK(what.find('\n') == std::string::npos, "error message is one line");
    COVPROP_FUZZ_CHECK(what.rfind("fuzz.yaml", 0) == 0, "error message names the file");
    return 0;
  }
  const covprop::LinearModel& m = loaded.model;
  try {
    m.Validate();
  } catch (const std::invalid_argument&) {
    COVPROP_FUZZ_CHECK(false, "a loaded model passes LinearModel::Validate()");
  }
  const Eigen::Index n = m.num_states();
  COVPROP_FUZZ_CHECK(loaded.P0.rows() == n && loaded.P0.cols() == n, "P0 is n x n");
  COVPROP_FUZZ_CHECK(loaded.P0.allFinite(), "P0 is finite");
  COVPROP_FUZZ_CHECK(loaded.P0 == loaded.P0.transpose(), "P0 is symmetric");
  COVPROP_FUZZ_CHECK(m.states.size() == n, "one name per state");
  COVPROP_FUZZ_CHECK(static_cast<Eigen::Index>(loaded.state_units.size()) == n,
                     "one unit per state");
  Eigen::Index next = 0;
  for (const covprop::ModelFileBlock& b : loaded.blocks) {
    COVPROP_FUZZ_CHECK(b.offset == next && b.size >= 0, "blocks tile the state vector");
    next += b.size;
  }
  COVPROP_FUZZ_CHECK(next == n, "blocks cover every state");
  return 0;
}
