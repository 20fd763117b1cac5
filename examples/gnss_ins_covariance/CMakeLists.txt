# Covariance analysis of the 69-state INS error model, aided by periodic GNSS position fixes
# (Joseph update) and unaided, against an installed covprop:
#
#     cmake --install build --prefix $HOME/.local          # in covprop's source tree
#     cmake -S examples/gnss_ins_covariance -B build-gnss -DCMAKE_PREFIX_PATH=$HOME/.local
#     cmake --build build-gnss && build-gnss/gnss_ins_covariance
cmake_minimum_required(VERSION 3.20)
project(covprop_gnss_ins_covariance LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(covprop REQUIRED)

add_executable(gnss_ins_covariance main.cpp)
target_link_libraries(gnss_ins_covariance PRIVATE covprop::covprop)
