find_package(GTest REQUIRED)
include(GoogleTest)

# One GoogleTest executable per unit: every tests/test_*.cpp becomes covprop_<name>.
# test_support.hpp holds the shared random-problem generators and property checks.
file(GLOB COVPROP_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src IN LISTS COVPROP_UNIT_TESTS)
  get_filename_component(name ${src} NAME_WE)
  add_executable(covprop_${name} ${src})
  target_link_libraries(covprop_${name} PRIVATE covprop::covprop GTest::gtest GTest::gtest_main)
  target_include_directories(covprop_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(covprop_${name} PRIVATE
    COVPROP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    COVPROP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(covprop_${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# Command tests (run the covprop binary) and the install/consumer test.
include(${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_tests.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.cmake OPTIONAL)
