# The covprop command-line tool: build/bin/covprop. One translation unit per command.
find_package(CLI11 CONFIG REQUIRED)

# main.cpp, one command_<name>.cpp per command and the shared printing helpers (globbed).
file(GLOB COVPROP_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# command_analyze.cpp and command_steady.cpp: their number formatters clash with analyze_output.cpp's.
covprop_unity_sources(COVPROP_CLI_SOURCES cli SOURCES ${COVPROP_CLI_SOURCES}
                      ALONE command_analyze.cpp command_steady.cpp)
add_executable(covprop_cli ${COVPROP_CLI_SOURCES})
set_target_properties(covprop_cli PROPERTIES OUTPUT_NAME covprop)
target_link_libraries(covprop_cli PRIVATE covprop::covprop CLI11::CLI11)
target_compile_definitions(covprop_cli PRIVATE COVPROP_VERSION="${PROJECT_VERSION}")
target_compile_options(covprop_cli PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)
if(COVPROP_SANITIZE MATCHES "fuzzer-no-link")
  # The fuzz targets' coverage instrumentation is for the library; the tool does not need it.
  target_compile_options(covprop_cli PRIVATE -fno-sanitize=fuzzer-no-link)
endif()
if(COVPROP_PRECOMPILED_HEADERS)
  target_precompile_headers(covprop_cli PRIVATE
    <cmath> <cstdio> <iostream> <memory> <string> <vector> <CLI/CLI.hpp> <Eigen/Dense>)
endif()

# Installed by cmake/CovpropInstall.cmake (bin/covprop).
