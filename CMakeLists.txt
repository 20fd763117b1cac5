cmake_minimum_required(VERSION 3.20)
project(covprop VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Tests, benchmarks and the command-line tool are on by default only when covprop is the
# top-level project (not when it is added with add_subdirectory by a consumer).
set(_covprop_top OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(_covprop_top ON)
endif()
option(COVPROP_BUILD_TESTS "Build the GoogleTest suite" ${_covprop_top})
option(COVPROP_BUILD_BENCHMARKS "Build the Google Benchmark suite" ${_covprop_top})
option(COVPROP_BUILD_CLI "Build the covprop command-line tool" ON)
option(COVPROP_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)
# Eigen, GoogleTest and CLI11 cost each translation unit 3-4 s of parsing; one precompiled header
# per target kind (library, tests, tool) pays that once. Private to covprop's own targets: the
# installed package and its consumers never see it. On by default with clang only: GCC 12 saves
# less (6 % of a full build, clang 2-3 s per file) and, reading libstdc++ from a PCH, no longer
# treats it as a system header, so its -Warray-bounds false positives in std::string show up.
set(_covprop_pch_default OFF)
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(_covprop_pch_default ON)
endif()
option(COVPROP_PRECOMPILED_HEADERS "Precompile the heavy third-party headers" ${_covprop_pch_default})
# Unity build of the library layers and the tool: each layer's sources are compiled in batches of
# COVPROP_UNITY_BATCH_SIZE files, so the Eigen templates they share are instantiated and optimized
# once per batch instead of once per file (a cold build of the library and the tool takes about
# 0.6x the compiler time; docs/reliability.md). Names in a source's anonymous namespace must then
# be unique within its batch: the few sources whose helpers clash are compiled alone
# (UNITY_ALONE, cmake/CovpropLayers.cmake). Tests and benchmarks are one file each.
option(COVPROP_UNITY_BUILD "Compile the library layers and the tool in unity batches" ON)
set(COVPROP_UNITY_BATCH_SIZE 8 CACHE STRING "Sources per unity batch (COVPROP_UNITY_BUILD)")
set(COVPROP_SANITIZE "" CACHE STRING
    "Sanitizers for every target, e.g. address,undefined (empty: none)")
if(COVPROP_SANITIZE)
  add_compile_options(-fsanitize=${COVPROP_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${COVPROP_SANITIZE})
endif()

include(GNUInstallDirs)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
set(BLA_VENDOR OpenBLAS)
find_package(BLAS REQUIRED)
find_package(LAPACK REQUIRED)
find_package(TBB REQUIRED)
find_package(SuiteSparse REQUIRED COMPONENTS CHOLMOD UMFPACK BTF AMD)
find_package(yaml-cpp REQUIRED)  # model files (models/src/model_file*.cpp)

# The layers, each an object library that sees only its own headers and those of the layers
# below it (docs/architecture.md):  core <- solvers <- models <- analysis <- cli.
# A header that includes a higher layer's header therefore fails to compile in its own layer
# (every public header is compiled in its layer by the layer's header check, and the
# layers.* tests prove the include directories keep the layers apart).
include(cmake/CovpropLayers.cmake)
add_subdirectory(core)
add_subdirectory(solvers)
add_subdirectory(models)
add_subdirectory(analysis)

# The one library consumers link: covprop::covprop, the objects of all four layers.
add_library(covprop STATIC)
add_library(covprop::covprop ALIAS covprop)
set_target_properties(covprop PROPERTIES EXPORT_NAME covprop LINKER_LANGUAGE CXX)
foreach(layer IN ITEMS core solvers models analysis)
  target_sources(covprop PRIVATE $<TARGET_OBJECTS:covprop_${layer}>)
  target_include_directories(covprop PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/${layer}/include>)
endforeach()
target_include_directories(covprop PUBLIC $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(covprop PUBLIC cxx_std_20)
target_link_libraries(covprop
  PUBLIC Eigen3::Eigen BLAS::BLAS  # BLAS public: see EIGEN_USE_BLAS in cmake/CovpropLayers.cmake
  PRIVATE ${COVPROP_PRIVATE_LIBRARIES})
target_compile_definitions(covprop PUBLIC EIGEN_USE_BLAS)

if(COVPROP_BUILD_CLI)
  add_subdirectory(cli)
endif()
if(COVPROP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(COVPROP_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(COVPROP_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
# The Python package covprop (python/, docs/python.md): on by default when pybind11 and Python 3
# with NumPy are found; python/detect.cmake prints one line saying why it is off otherwise.
include(python/detect.cmake)
option(COVPROP_PYTHON "Build the Python package covprop (pybind11)" ${COVPROP_PYTHON_FOUND})
if(COVPROP_PYTHON)
  add_subdirectory(python)
endif()

include(cmake/CovpropInstall.cmake)

# The API reference (docs/api/README.md): `cmake --build build --target docs`, warnings are
# errors. Only when Doxygen is installed; never part of the default build.
find_package(Doxygen QUIET)
if(DOXYGEN_FOUND)
  set(COVPROP_DOXYGEN_OUT ${PROJECT_BINARY_DIR}/docs/api)
  set(COVPROP_DOXYGEN_INPUT "")
  set(COVPROP_DOXYGEN_STRIP_INC "")
  foreach(layer IN ITEMS core solvers models analysis)
    string(APPEND COVPROP_DOXYGEN_INPUT " ${PROJECT_SOURCE_DIR}/${layer}/include")
    string(APPEND COVPROP_DOXYGEN_STRIP_INC " ${PROJECT_SOURCE_DIR}/${layer}/include")
  endforeach()
  string(APPEND COVPROP_DOXYGEN_INPUT " ${PROJECT_SOURCE_DIR}/docs/architecture.md")
  configure_file(docs/api/Doxyfile.in ${COVPROP_DOXYGEN_OUT}/Doxyfile @ONLY)
  add_custom_target(docs
    COMMAND ${CMAKE_COMMAND} -E make_directory ${COVPROP_DOXYGEN_OUT}
    COMMAND ${DOXYGEN_EXECUTABLE} ${COVPROP_DOXYGEN_OUT}/Doxyfile
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    COMMENT "API reference (Doxygen, warnings as errors) in ${COVPROP_DOXYGEN_OUT}/html"
    VERBATIM)
endif()
