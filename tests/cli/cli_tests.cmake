# Command tests: every tests/test_cli*.cpp runs the built covprop binary, whose path it gets as
# COVPROP_CLI_PATH (tests/test_paths.hpp, defined where COVPROP_HAS_CLI is). Without the
# command-line tool (COVPROP_BUILD_CLI=OFF) those executables still build and skip their tests.
foreach(src IN LISTS COVPROP_UNIT_TESTS)
  get_filename_component(name ${src} NAME_WE)
  if(name MATCHES "^test_cli" AND TARGET covprop_${name} AND TARGET covprop_cli)
    target_compile_definitions(covprop_${name} PRIVATE COVPROP_HAS_CLI)
    add_dependencies(covprop_${name} covprop_cli)
  endif()
endforeach()
