# Install/consumer test (label "install"), included by tests/CMakeLists.txt:
#   covprop_install            cmake --install the build tree into a fresh prefix, check the files
#   covprop_consumer_configure configure examples/consumer against that prefix only
#   covprop_consumer_build     build it
#   covprop_consumer_run       run it (solves two seed examples, checks their closed forms)
# Chained with fixtures, so `ctest -R covprop_consumer_run` runs the whole chain.

set(COVPROP_INSTALL_TEST_PREFIX "${CMAKE_BINARY_DIR}/install-test-prefix")
set(COVPROP_INSTALL_TEST_CONSUMER "${CMAKE_BINARY_DIR}/install-test-consumer")
set(_covprop_install_dir "${CMAKE_CURRENT_LIST_DIR}")

add_test(NAME covprop_install
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${CMAKE_BINARY_DIR}
    -DPREFIX=${COVPROP_INSTALL_TEST_PREFIX}
    -DCONFIG=$<CONFIG>
    -DLIBDIR=${CMAKE_INSTALL_LIBDIR}
    -DINCLUDEDIR=${CMAKE_INSTALL_INCLUDEDIR}
    -DBINDIR=${CMAKE_INSTALL_BINDIR}
    -DEXPECT_CLI=$<TARGET_EXISTS:covprop_cli>
    -P ${_covprop_install_dir}/install_step.cmake)
set_tests_properties(covprop_install PROPERTIES
  LABELS install FIXTURES_SETUP covprop_installed TIMEOUT 120
  # Nothing else writes the prefix; RESOURCE_LOCK keeps two ctest runs' steps apart.
  RESOURCE_LOCK covprop_install_prefix)

add_test(NAME covprop_consumer_configure
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}/examples/consumer
    -DBINARY_DIR=${COVPROP_INSTALL_TEST_CONSUMER}
    -DPREFIX=${COVPROP_INSTALL_TEST_PREFIX}
    -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    -DBUILD_TYPE=$<CONFIG>
    -P ${_covprop_install_dir}/consumer_configure_step.cmake)
set_tests_properties(covprop_consumer_configure PROPERTIES
  LABELS install FIXTURES_REQUIRED covprop_installed FIXTURES_SETUP covprop_consumer_configured
  TIMEOUT 120 RESOURCE_LOCK covprop_install_prefix)

add_test(NAME covprop_consumer_build
  COMMAND ${CMAKE_COMMAND} --build ${COVPROP_INSTALL_TEST_CONSUMER} --config $<CONFIG>)
set_tests_properties(covprop_consumer_build PROPERTIES
  LABELS install FIXTURES_REQUIRED "covprop_installed;covprop_consumer_configured"
  FIXTURES_SETUP covprop_consumer_built TIMEOUT 300 RESOURCE_LOCK covprop_install_prefix)

# The consumer is built with the single-config generators CI uses (Ninja or Makefiles); with a
# multi-config one its binary lies in a per-config subfolder.
if(CMAKE_CONFIGURATION_TYPES)
  set(_covprop_consumer_exe "${COVPROP_INSTALL_TEST_CONSUMER}/$<CONFIG>/app")
else()
  set(_covprop_consumer_exe "${COVPROP_INSTALL_TEST_CONSUMER}/app")
endif()
add_test(NAME covprop_consumer_run COMMAND ${_covprop_consumer_exe})
set_tests_properties(covprop_consumer_run PROPERTIES
  LABELS install
  FIXTURES_REQUIRED "covprop_installed;covprop_consumer_configured;covprop_consumer_built"
  TIMEOUT 60 PASS_REGULAR_EXPRESSION "consumer: OK")

unset(_covprop_consumer_exe)
