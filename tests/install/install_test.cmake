# Install/consumer test (label "install"), included by tests/CMakeLists.txt:
#   covprop_install            cmake --install the build tree into a fresh prefix, check the files
#   covprop_<example>_configure configure examples/<example> against that prefix only
#   covprop_<example>_build     build it
#   covprop_<example>_run       run it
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

# Every stand-alone example project is configured against the installed prefix only, built and
# run: examples/consumer (solves two seed examples and prints "consumer: OK"), examples/ekf_predict
# (a filter's predict/update loop), examples/gnss_ins_covariance (the 69-state INS, aided and
# unaided) and examples/aided_ins (ins69_gnss.yaml through AnalyzeCovariance, "aided_ins: OK"). A run passes on exit status 0 and, where given, its PASS_REGEX.
function(covprop_add_example_test name exe pass_regex)
  set(src "${PROJECT_SOURCE_DIR}/examples/${name}")
  set(bin "${CMAKE_BINARY_DIR}/install-test-${name}")
  add_test(NAME covprop_${name}_configure
    COMMAND ${CMAKE_COMMAND}
      -DSOURCE_DIR=${src}
      -DBINARY_DIR=${bin}
      -DPREFIX=${COVPROP_INSTALL_TEST_PREFIX}
      -DGENERATOR=${CMAKE_GENERATOR}
      -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
      -DBUILD_TYPE=$<CONFIG>
      -P ${_covprop_install_dir}/consumer_configure_step.cmake)
  set_tests_properties(covprop_${name}_configure PROPERTIES
    LABELS install FIXTURES_REQUIRED covprop_installed FIXTURES_SETUP covprop_${name}_configured
    TIMEOUT 120 RESOURCE_LOCK covprop_install_prefix)
  add_test(NAME covprop_${name}_build COMMAND ${CMAKE_COMMAND} --build ${bin} --config $<CONFIG>)
  set_tests_properties(covprop_${name}_build PROPERTIES
    LABELS install FIXTURES_REQUIRED "covprop_installed;covprop_${name}_configured"
    FIXTURES_SETUP covprop_${name}_built TIMEOUT 300 RESOURCE_LOCK covprop_install_prefix)
  # Single-config generators (what CI uses) put the binary at the top of the build folder.
  if(CMAKE_CONFIGURATION_TYPES)
    set(exe_path "${bin}/$<CONFIG>/${exe}")
  else()
    set(exe_path "${bin}/${exe}")
  endif()
  add_test(NAME covprop_${name}_run COMMAND ${exe_path})
  set_tests_properties(covprop_${name}_run PROPERTIES LABELS install TIMEOUT 120
    FIXTURES_REQUIRED "covprop_installed;covprop_${name}_configured;covprop_${name}_built")
  if(pass_regex)
    set_tests_properties(covprop_${name}_run PROPERTIES PASS_REGULAR_EXPRESSION "${pass_regex}")
  endif()
endfunction()

covprop_add_example_test(consumer app "consumer: OK")
covprop_add_example_test(ekf_predict ekf_predict "")
covprop_add_example_test(gnss_ins_covariance gnss_ins_covariance "")
covprop_add_example_test(aided_ins aided_ins "aided_ins: OK")
