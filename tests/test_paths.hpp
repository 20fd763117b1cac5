// Where the tests find the source tree, tests/data and the covprop binary.
//
// The paths are compiled into one generated translation unit (tests/CMakeLists.txt,
// test_paths.cpp in the build tree), not passed as -D flags: every other test's compile command
// is then the same in every clone and build folder, so a compiler cache (ccache with
// CCACHE_BASEDIR, as scripts/setup runs it) serves them to a fresh clone.
#pragma once

namespace covprop_test {
const char* SourceDir();    ///< the source tree
const char* TestDataDir();  ///< tests/data
const char* CliPath();      ///< the covprop binary; "" when the tool is not built
}  // namespace covprop_test

#define COVPROP_SOURCE_DIR (::covprop_test::SourceDir())
#define COVPROP_TEST_DATA_DIR (::covprop_test::TestDataDir())
// Only the command tests of a tree that builds the tool see COVPROP_CLI_PATH (they skip without).
#ifdef COVPROP_HAS_CLI
#define COVPROP_CLI_PATH (::covprop_test::CliPath())
#endif
