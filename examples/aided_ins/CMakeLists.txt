# aided_ins: a stand-alone program that loads examples/models/ins69_gnss.yaml (the 69-state INS
# with 1 Hz GNSS position fixes and a 60 s outage) through covprop's model-file reader, runs the
# aided covariance analysis, and prints the position sigma before, inside and after the outage,
# the largest error-budget sources and a design-versus-truth comparison (a 15-state filter).
#
# Against an installed covprop (what the install test does):
#     cmake --install build --prefix $HOME/.local             # in covprop's source tree
#     cmake -S examples/aided_ins -B build-aided -DCMAKE_PREFIX_PATH=$HOME/.local
#     cmake --build build-aided && build-aided/aided_ins [path/to/ins69_gnss.yaml]
#
# Against a covprop source tree without installing it:
#     cmake -S examples/aided_ins -B build-aided -DCOVPROP_SOURCE_DIR=/path/to/covprop
#     cmake --build build-aided && build-aided/aided_ins
cmake_minimum_required(VERSION 3.20)
project(covprop_aided_ins LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(COVPROP_SOURCE_DIR "" CACHE PATH "covprop source tree to build with (instead of find_package)")
if(COVPROP_SOURCE_DIR)
  set(COVPROP_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(COVPROP_BUILD_BENCHMARKS OFF CACHE BOOL "" FORCE)
  set(COVPROP_BUILD_CLI OFF CACHE BOOL "" FORCE)
  add_subdirectory(${COVPROP_SOURCE_DIR} covprop-build EXCLUDE_FROM_ALL)
else()
  find_package(covprop REQUIRED)
endif()

add_executable(aided_ins main.cpp)
target_link_libraries(aided_ins PRIVATE covprop::covprop)
# The bundled models beside this example (a path on the command line overrides it).
target_compile_definitions(aided_ins PRIVATE
  AIDED_INS_MODELS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../models")
