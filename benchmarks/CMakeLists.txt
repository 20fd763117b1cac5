# covprop-bench: covprop's dense Lyapunov methods against SLICOT SB03MD/SB03OD and LAPACK, plus
# discretization, propagation and the Allan variance of recorded data (allan_bench.cpp; see docs/benchmarks.md;
# scripts/bench builds, runs and writes the report). SLICOT is linked here only, never into the
# library.
find_package(benchmark REQUIRED)
find_library(SLICOT_LIBRARY NAMES slicot DOC "SLICOT (Fortran), reference for covprop-bench")
if(NOT SLICOT_LIBRARY)
  message(FATAL_ERROR
    "covprop-bench needs SLICOT (Debian: libslicot-dev); set SLICOT_LIBRARY to libslicot, "
    "or configure with -DCOVPROP_BUILD_BENCHMARKS=OFF")
endif()

# Every *_bench.cpp joins the one benchmark binary (globbed).
file(GLOB COVPROP_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
add_executable(covprop-bench ${COVPROP_BENCH_SOURCES})
target_link_libraries(covprop-bench PRIVATE
  covprop::covprop covprop_internal benchmark::benchmark ${SLICOT_LIBRARY} LAPACK::LAPACK BLAS::BLAS)
target_compile_options(covprop-bench PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
# aided_bench.cpp times the two parts of the analysis layer's private update kernel.
target_include_directories(covprop-bench PRIVATE ${PROJECT_SOURCE_DIR}/analysis/src)

# CAREX/DAREX accuracy sweep (docs/riccati.md#carex-and-darex): a separate small executable,
# run by scripts/bench --collections together with benchmarks/scipy_riccati.py.
add_executable(covprop-riccati-collections ${CMAKE_CURRENT_SOURCE_DIR}/riccati_collections.cpp)
target_link_libraries(covprop-riccati-collections PRIVATE
  covprop::covprop ${SLICOT_LIBRARY} LAPACK::LAPACK BLAS::BLAS)
target_compile_options(covprop-riccati-collections PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
