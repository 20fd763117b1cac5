# cmake -P script (CTest python.install): installs the python component of BUILD_DIR into a
# fresh PREFIX, then imports the installed package (not the build tree's) and solves once.
file(REMOVE_RECURSE "${PREFIX}")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${PREFIX}"
                        --component python RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install --component python failed (${rc})")
endif()
if(IS_ABSOLUTE "${SITE}")
  message(STATUS "COVPROP_PYTHON_INSTALL_DIR is absolute (${SITE}): nothing to import here")
  return()
endif()
string(CONCAT code "import covprop, numpy as np, os, sys\n"
         "assert os.path.realpath(covprop.__file__).startswith(os.path.realpath(sys.argv[1])), covprop.__file__\n"
         "P, s = covprop.solve_lyapunov([[-0.5]], [[1.0]])\n"
         "assert P[0, 0] == 1.0 and s.status == 'success'\n"
         "print('installed covprop OK:', covprop.__file__)\n")
execute_process(COMMAND "${CMAKE_COMMAND}" -E env "PYTHONPATH=${PREFIX}/${SITE}"
                        "${PYTHON}" -c "${code}" "${PREFIX}/${SITE}"
                WORKING_DIRECTORY "${PREFIX}" RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the installed package does not import")
endif()
