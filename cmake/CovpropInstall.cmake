# Install rules and the exported CMake package `covprop`.
#
# After `cmake --install build --prefix PREFIX` a consumer writes
#
#     find_package(covprop REQUIRED)          # with PREFIX in CMAKE_PREFIX_PATH
#     target_link_libraries(app PRIVATE covprop::covprop)
#
# Installed: the library (lib/), the public headers (include/covprop/, by core/ and solvers/),
# the command-line tool (bin/covprop, when it is built) and, in lib/cmake/covprop/,
# covpropConfig.cmake, covpropConfigVersion.cmake, covpropTargets*.cmake and the
# FindSuiteSparse.cmake module the config uses to recreate the SuiteSparse targets.

include(CMakePackageConfigHelpers)

set(COVPROP_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/covprop"
    CACHE STRING "Where covpropConfig.cmake is installed (relative to the prefix)")
mark_as_advanced(COVPROP_INSTALL_CMAKEDIR)

install(TARGETS covprop EXPORT covpropTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# The command-line tool (cli/ names its target covprop_cli, OUTPUT_NAME covprop).
if(TARGET covprop_cli)
  install(TARGETS covprop_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

install(EXPORT covpropTargets
  FILE covpropTargets.cmake
  NAMESPACE covprop::
  DESTINATION ${COVPROP_INSTALL_CMAKEDIR})

# The static library's PRIVATE dependencies appear in the export as $<LINK_ONLY:...>, so the
# config must recreate those targets; it needs the BLAS vendor this build used.
set(COVPROP_CONFIG_BLA_VENDOR "${BLA_VENDOR}")
configure_package_config_file(
  ${PROJECT_SOURCE_DIR}/cmake/covpropConfig.cmake.in
  ${PROJECT_BINARY_DIR}/covpropConfig.cmake
  INSTALL_DESTINATION ${COVPROP_INSTALL_CMAKEDIR})
write_basic_package_version_file(
  ${PROJECT_BINARY_DIR}/covpropConfigVersion.cmake
  VERSION ${PROJECT_VERSION}
  COMPATIBILITY SameMajorVersion)
install(FILES
  ${PROJECT_BINARY_DIR}/covpropConfig.cmake
  ${PROJECT_BINARY_DIR}/covpropConfigVersion.cmake
  ${PROJECT_SOURCE_DIR}/cmake/FindSuiteSparse.cmake
  DESTINATION ${COVPROP_INSTALL_CMAKEDIR})

# The build tree is a package too: `-Dcovprop_DIR=/path/to/build` lets a project use covprop
# without installing it (covpropConfig.cmake above, the targets and FindSuiteSparse beside it).
export(EXPORT covpropTargets FILE ${PROJECT_BINARY_DIR}/covpropTargets.cmake NAMESPACE covprop::)
configure_file(${PROJECT_SOURCE_DIR}/cmake/FindSuiteSparse.cmake
               ${PROJECT_BINARY_DIR}/FindSuiteSparse.cmake COPYONLY)
