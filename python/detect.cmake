# Included by the top-level CMakeLists.txt before option(COVPROP_PYTHON): finds Python 3 (with
# NumPy) and pybind11 and sets COVPROP_PYTHON_FOUND, the option's default. The interpreter is
# Python3_EXECUTABLE, by default /usr/bin/python3 where it exists: the Debian packages
# (pybind11-dev, python3-numpy, python3-scipy, ...) serve that one, not a pyenv `python3`
# that may come first on PATH.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the covprop package")
endif()
set(COVPROP_PYTHON_FOUND OFF)
set(COVPROP_PYTHON_USABLE OFF)  # everything found (COVPROP_PYTHON=ON can then build it)
find_package(Python3 QUIET COMPONENTS Interpreter Development.Module NumPy)
if(NOT Python3_Interpreter_FOUND OR NOT Python3_Development.Module_FOUND)
  set(_covprop_python_why "no Python 3 interpreter with its development headers (python3-dev)")
elseif(NOT Python3_NumPy_FOUND)
  set(_covprop_python_why "no NumPy for ${Python3_EXECUTABLE} (python3-numpy)")
else()
  find_package(pybind11 2.6 CONFIG QUIET)
  if(NOT pybind11_FOUND)
    set(_covprop_python_why "no pybind11 (pybind11-dev)")
  elseif(COVPROP_SANITIZE)
    # An instrumented extension does not load into the uninstrumented interpreter (the
    # sanitizer runtime must come first), so sanitizer trees (scripts/sanitize, scripts/tsan)
    # leave it out unless asked for.
    set(COVPROP_PYTHON_USABLE ON)
    set(_covprop_python_why "sanitizer build (COVPROP_SANITIZE=${COVPROP_SANITIZE})")
  else()
    set(COVPROP_PYTHON_USABLE ON)
    set(COVPROP_PYTHON_FOUND ON)
  endif()
endif()
if(COVPROP_PYTHON_FOUND)
  message(STATUS "covprop: Python package on by default (Python ${Python3_VERSION} "
                 "${Python3_EXECUTABLE}, pybind11 ${pybind11_VERSION})")
else()
  message(STATUS "covprop: Python package off by default: ${_covprop_python_why}")
endif()
