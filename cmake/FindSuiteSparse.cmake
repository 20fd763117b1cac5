# FindSuiteSparse
# ---------------
# Finds the SuiteSparse components covprop uses (Debian's SuiteSparse 5.12 ships no CMake
# package configuration). Components: CHOLMOD UMFPACK BTF AMD (and the ones they need:
# COLAMD CAMD CCOLAMD SuiteSparse_config).
#
# Imported targets: SuiteSparse::<COMPONENT> and SuiteSparse::config.
# Variables: SuiteSparse_FOUND, SuiteSparse_INCLUDE_DIR, SuiteSparse_<COMPONENT>_LIBRARY.

find_path(SuiteSparse_INCLUDE_DIR NAMES SuiteSparse_config.h
  PATH_SUFFIXES suitesparse include/suitesparse)
find_library(SuiteSparse_config_LIBRARY NAMES suitesparseconfig)

set(_ss_known CHOLMOD UMFPACK BTF AMD COLAMD CAMD CCOLAMD)
set(_ss_lib_CHOLMOD cholmod)
set(_ss_lib_UMFPACK umfpack)
set(_ss_lib_BTF btf)
set(_ss_lib_AMD amd)
set(_ss_lib_COLAMD colamd)
set(_ss_lib_CAMD camd)
set(_ss_lib_CCOLAMD ccolamd)
set(_ss_hdr_CHOLMOD cholmod.h)
set(_ss_hdr_UMFPACK umfpack.h)
set(_ss_hdr_BTF btf.h)
set(_ss_hdr_AMD amd.h)
set(_ss_hdr_COLAMD colamd.h)
set(_ss_hdr_CAMD camd.h)
set(_ss_hdr_CCOLAMD ccolamd.h)
# What each component links besides itself.
set(_ss_deps_CHOLMOD AMD COLAMD CAMD CCOLAMD)
set(_ss_deps_UMFPACK AMD CHOLMOD)

set(_ss_components ${SuiteSparse_FIND_COMPONENTS})
if(NOT _ss_components)
  set(_ss_components CHOLMOD UMFPACK BTF AMD)
endif()
foreach(_ss_c IN LISTS _ss_components)
  if(NOT _ss_c IN_LIST _ss_known)
    message(FATAL_ERROR "FindSuiteSparse: unknown component ${_ss_c}")
  endif()
endforeach()
# The requested components and everything they need, transitively (UMFPACK -> CHOLMOD -> ...).
set(_ss_all ${_ss_components})
set(_ss_i 0)
list(LENGTH _ss_all _ss_n)
while(_ss_i LESS _ss_n)
  list(GET _ss_all ${_ss_i} _ss_c)
  foreach(_ss_d IN LISTS _ss_deps_${_ss_c})
    if(NOT _ss_d IN_LIST _ss_all)
      list(APPEND _ss_all ${_ss_d})
    endif()
  endforeach()
  math(EXPR _ss_i "${_ss_i} + 1")
  list(LENGTH _ss_all _ss_n)
endwhile()

set(_ss_required_vars SuiteSparse_INCLUDE_DIR SuiteSparse_config_LIBRARY)
foreach(_ss_c IN LISTS _ss_all)
  find_library(SuiteSparse_${_ss_c}_LIBRARY NAMES ${_ss_lib_${_ss_c}})
  mark_as_advanced(SuiteSparse_${_ss_c}_LIBRARY)
  if(SuiteSparse_${_ss_c}_LIBRARY AND SuiteSparse_config_LIBRARY AND SuiteSparse_INCLUDE_DIR
     AND EXISTS "${SuiteSparse_INCLUDE_DIR}/${_ss_hdr_${_ss_c}}")
    set(SuiteSparse_${_ss_c}_FOUND TRUE)
  else()
    set(SuiteSparse_${_ss_c}_FOUND FALSE)
  endif()
endforeach()
# A component is usable only when everything it links is (its target would dangle otherwise).
set(_ss_changed TRUE)
while(_ss_changed)
  set(_ss_changed FALSE)
  foreach(_ss_c IN LISTS _ss_all)
    if(SuiteSparse_${_ss_c}_FOUND)
      foreach(_ss_d IN LISTS _ss_deps_${_ss_c})
        if(NOT SuiteSparse_${_ss_d}_FOUND)
          set(SuiteSparse_${_ss_c}_FOUND FALSE)
          set(_ss_changed TRUE)
        endif()
      endforeach()
    endif()
  endforeach()
endwhile()

if(SuiteSparse_INCLUDE_DIR AND EXISTS "${SuiteSparse_INCLUDE_DIR}/SuiteSparse_config.h")
  file(STRINGS "${SuiteSparse_INCLUDE_DIR}/SuiteSparse_config.h" _ss_ver
       REGEX "#define SUITESPARSE_(MAIN|SUB)_VERSION[ \t]+[0-9]+")
  string(REGEX REPLACE ".*MAIN_VERSION[ \t]+([0-9]+).*" "\\1" _ss_major "${_ss_ver}")
  string(REGEX REPLACE ".*SUB_VERSION[ \t]+([0-9]+).*" "\\1" _ss_minor "${_ss_ver}")
  set(SuiteSparse_VERSION "${_ss_major}.${_ss_minor}")
endif()

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(SuiteSparse
  REQUIRED_VARS ${_ss_required_vars}
  VERSION_VAR SuiteSparse_VERSION
  HANDLE_COMPONENTS)

if(SuiteSparse_FOUND)
  if(NOT TARGET SuiteSparse::config)
    add_library(SuiteSparse::config UNKNOWN IMPORTED)
    set_target_properties(SuiteSparse::config PROPERTIES
      IMPORTED_LOCATION "${SuiteSparse_config_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${SuiteSparse_INCLUDE_DIR}")
  endif()
  foreach(_ss_c IN LISTS _ss_all)
    if(SuiteSparse_${_ss_c}_FOUND AND NOT TARGET SuiteSparse::${_ss_c})
      add_library(SuiteSparse::${_ss_c} UNKNOWN IMPORTED)
      set(_ss_links SuiteSparse::config)
      foreach(_ss_d IN LISTS _ss_deps_${_ss_c})
        list(APPEND _ss_links SuiteSparse::${_ss_d})
      endforeach()
      set_target_properties(SuiteSparse::${_ss_c} PROPERTIES
        IMPORTED_LOCATION "${SuiteSparse_${_ss_c}_LIBRARY}"
        INTERFACE_INCLUDE_DIRECTORIES "${SuiteSparse_INCLUDE_DIR}"
        INTERFACE_LINK_LIBRARIES "${_ss_links}")
    endif()
  endforeach()
endif()
mark_as_advanced(SuiteSparse_INCLUDE_DIR SuiteSparse_config_LIBRARY)
unset(_ss_c)
unset(_ss_d)
unset(_ss_i)
unset(_ss_n)
unset(_ss_changed)
unset(_ss_links)
