# cmake -P script: configure the stand-alone consumer SOURCE_DIR in a fresh BINARY_DIR against
# the installed PREFIX only, and check that find_package(covprop) took the package from there.
foreach(v SOURCE_DIR BINARY_DIR PREFIX GENERATOR)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "consumer_configure_step.cmake: ${v} not set")
  endif()
endforeach()

file(REMOVE_RECURSE "${BINARY_DIR}")

set(args -S "${SOURCE_DIR}" -B "${BINARY_DIR}" -G "${GENERATOR}"
    "-DCMAKE_PREFIX_PATH=${PREFIX}"
    # Neither the user nor the system package registry may supply covprop.
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
    -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF)
if(CXX_COMPILER)
  list(APPEND args "-DCMAKE_CXX_COMPILER=${CXX_COMPILER}")
endif()
if(BUILD_TYPE)
  list(APPEND args "-DCMAKE_BUILD_TYPE=${BUILD_TYPE}")
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" ${args} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring the consumer failed (${rc})")
endif()

# covprop_DIR must point into the installed prefix, not the build or source tree.
file(STRINGS "${BINARY_DIR}/CMakeCache.txt" dir_line REGEX "^covprop_DIR:")
string(REGEX REPLACE "^covprop_DIR:[A-Z]+=" "" covprop_dir "${dir_line}")
file(REAL_PATH "${PREFIX}" real_prefix)
if(EXISTS "${covprop_dir}")
  file(REAL_PATH "${covprop_dir}" covprop_dir)
endif()
string(FIND "${covprop_dir}/" "${real_prefix}/" at)
if(NOT at EQUAL 0)
  message(FATAL_ERROR "find_package(covprop) used '${covprop_dir}', not the package in ${PREFIX}")
endif()
message(STATUS "consumer configured with covprop_DIR=${covprop_dir}")
