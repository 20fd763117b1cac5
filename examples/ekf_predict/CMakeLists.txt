# ekf_predict: a stand-alone program running a filter's covariance cycle (predict at 100 Hz,
# Joseph-form position update at 1 Hz) on a small INS-like block model with covprop.
#
# Against an installed covprop (what the install test does):
#     cmake --install build --prefix $HOME/.local             # in covprop's source tree
#     cmake -S examples/ekf_predict -B build-ekf -DCMAKE_PREFIX_PATH=$HOME/.local
#     cmake --build build-ekf && build-ekf/ekf_predict
#
# Against a covprop source tree without installing it (the library is then built as part of
# this project, tests, benchmarks and the command-line tool off):
#     cmake -S examples/ekf_predict -B build-ekf -DCOVPROP_SOURCE_DIR=/path/to/covprop
#     cmake --build build-ekf && build-ekf/ekf_predict
cmake_minimum_required(VERSION 3.20)
project(covprop_ekf_predict LANGUAGES C CXX)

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

add_executable(ekf_predict main.cpp)
# covprop::covprop brings the include path, C++20 and the libraries covprop links.
target_link_libraries(ekf_predict PRIVATE covprop::covprop)
