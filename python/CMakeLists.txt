# The Python package covprop (docs/python.md): the extension module covprop._covprop plus the
# pure-Python files of python/covprop, assembled in ${PROJECT_BINARY_DIR}/python so that
# `PYTHONPATH=build/python python3 -c "import covprop"` works without installing.
if(NOT COVPROP_PYTHON_USABLE)
  message(FATAL_ERROR "COVPROP_PYTHON is ON but ${_covprop_python_why}")
endif()

set(COVPROP_PYTHON_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python/covprop)

# Three translation units (module and types, solvers, models and analysis): pybind11 is heavy to
# compile, and each binding TU costs about as much as the whole layer it wraps.
pybind11_add_module(covprop_python MODULE NO_EXTRAS
  src/module.cpp src/bind_solvers.cpp src/bind_analysis.cpp)
target_link_libraries(covprop_python PRIVATE covprop)
target_compile_options(covprop_python PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
set_target_properties(covprop_python PROPERTIES
  OUTPUT_NAME _covprop
  LIBRARY_OUTPUT_DIRECTORY ${COVPROP_PYTHON_PACKAGE_DIR})

# The .py / .pyi files, copied next to the module at build time (a copy, not a link: the build
# tree then works as a self-contained package, and an edit shows up after the next build).
file(GLOB _covprop_py_files CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/covprop/*.py ${CMAKE_CURRENT_SOURCE_DIR}/covprop/*.pyi
  ${CMAKE_CURRENT_SOURCE_DIR}/covprop/py.typed)
set(_covprop_py_outputs)
foreach(f IN LISTS _covprop_py_files)
  get_filename_component(name ${f} NAME)
  add_custom_command(OUTPUT ${COVPROP_PYTHON_PACKAGE_DIR}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${COVPROP_PYTHON_PACKAGE_DIR}/${name}
    DEPENDS ${f} VERBATIM)
  list(APPEND _covprop_py_outputs ${COVPROP_PYTHON_PACKAGE_DIR}/${name})
endforeach()
add_custom_target(covprop_python_files ALL DEPENDS ${_covprop_py_outputs})
add_dependencies(covprop_python covprop_python_files)
message(STATUS "covprop: Python package in ${PROJECT_BINARY_DIR}/python "
               "(PYTHONPATH=${PROJECT_BINARY_DIR}/python ${Python3_EXECUTABLE})")

# Installation into the interpreter's site-packages. A relative directory is under the install
# prefix: the default is Python3_SITEARCH relative to the interpreter's own prefix, so
# `cmake --install build --prefix /usr` (the interpreter's prefix) lands in its site-packages and
# any other prefix gets the same layout below it (then add it to PYTHONPATH).
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import sys; print(sys.prefix)"
  OUTPUT_VARIABLE _covprop_py_prefix OUTPUT_STRIP_TRAILING_WHITESPACE)
file(RELATIVE_PATH _covprop_py_site "${_covprop_py_prefix}" "${Python3_SITEARCH}")
if(_covprop_py_site MATCHES "^\\.\\.")
  set(_covprop_py_site "${Python3_SITEARCH}")
endif()
set(COVPROP_PYTHON_INSTALL_DIR "${_covprop_py_site}" CACHE STRING
  "Where cmake --install puts the Python package (relative: under CMAKE_INSTALL_PREFIX)")
install(TARGETS covprop_python LIBRARY DESTINATION ${COVPROP_PYTHON_INSTALL_DIR}/covprop
  COMPONENT python)
install(FILES ${_covprop_py_files} DESTINATION ${COVPROP_PYTHON_INSTALL_DIR}/covprop
  COMPONENT python)

# The pytest suite, one CTest test per file (label python): the package from the build tree, the
# tool for the CLI comparisons.
if(COVPROP_BUILD_TESTS)
  file(GLOB _covprop_py_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
  set(_cli "")
  if(TARGET covprop_cli)
    set(_cli "COVPROP_CLI=$<TARGET_FILE:covprop_cli>")
  endif()
  foreach(t IN LISTS _covprop_py_tests)
    get_filename_component(name ${t} NAME_WE)
    add_test(NAME python.${name}
      COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(python.${name} PROPERTIES LABELS python TIMEOUT 120
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;${_cli}")
  endforeach()
  add_test(NAME python.install
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
            -DPREFIX=${PROJECT_BINARY_DIR}/python-install-test -DSITE=${COVPROP_PYTHON_INSTALL_DIR}
            -DPYTHON=${Python3_EXECUTABLE} -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
  set_tests_properties(python.install PROPERTIES LABELS "python;install" TIMEOUT 120)
endif()
