# A stand-alone program that uses an installed covprop:
#
#     cmake --install build --prefix $HOME/.local          # in covprop's source tree
#     cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=$HOME/.local
#     cmake --build build-consumer && build-consumer/app
cmake_minimum_required(VERSION 3.20)
project(covprop_consumer LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(covprop REQUIRED)

add_executable(app main.cpp)
# covprop::covprop brings the include path, C++20 and the libraries covprop links.
target_link_libraries(app PRIVATE covprop::covprop)
