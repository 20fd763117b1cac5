# libFuzzer targets (COVPROP_BUILD_FUZZERS=ON, clang only). Built in their own tree by
# scripts/fuzz, never by the normal build:
#   CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DCOVPROP_BUILD_FUZZERS=ON \
#       -DCOVPROP_SANITIZE=address,undefined,fuzzer-no-link
# COVPROP_SANITIZE instruments the whole library for coverage (fuzzer-no-link) and memory
# errors; each target below adds the libFuzzer driver (-fsanitize=fuzzer) at link time.
# One executable per fuzz/<name>_fuzzer.cpp, named covprop_<name>_fuzzer; its seed corpus is
# fuzz/corpus/<name>/.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "COVPROP_BUILD_FUZZERS needs clang (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}")
endif()
if(NOT COVPROP_SANITIZE MATCHES "fuzzer-no-link")
  message(WARNING "COVPROP_SANITIZE does not contain fuzzer-no-link: the library is not "
                  "coverage-instrumented and fuzzing will be blind inside it")
endif()

file(GLOB COVPROP_FUZZERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzzer.cpp)
foreach(src IN LISTS COVPROP_FUZZERS)
  get_filename_component(name ${src} NAME_WE)
  add_executable(covprop_${name} ${src})
  target_link_libraries(covprop_${name} PRIVATE covprop::covprop)
  target_compile_options(covprop_${name} PRIVATE -fsanitize=fuzzer -Wall -Wextra)
  target_link_options(covprop_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
