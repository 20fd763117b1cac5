# Command tests: tests/test_cli.cpp runs the built covprop binary. Without the command-line
# tool (COVPROP_BUILD_CLI=OFF) the test executable still builds and skips its tests.
if(TARGET covprop_test_cli AND TARGET covprop_cli)
  target_compile_definitions(covprop_test_cli PRIVATE
    COVPROP_CLI_PATH="$<TARGET_FILE:covprop_cli>")
  add_dependencies(covprop_test_cli covprop_cli)
endif()
if(TARGET covprop_test_cli_discretize AND TARGET covprop_cli)
  target_compile_definitions(covprop_test_cli_discretize PRIVATE COVPROP_CLI_PATH="$<TARGET_FILE:covprop_cli>")
  add_dependencies(covprop_test_cli_discretize covprop_cli)
endif()
