# SuiteSparse 5.12 (Debian 12) ships no CMake or pkg-config files: find
# cholmod.h under suitesparse/ and the library by hand.
# Defines CHOLMOD::CHOLMOD.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(CHOLMOD_LIBRARY cholmod)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(CHOLMOD REQUIRED_VARS CHOLMOD_LIBRARY CHOLMOD_INCLUDE_DIR)
if(CHOLMOD_FOUND AND NOT TARGET CHOLMOD::CHOLMOD)
  add_library(CHOLMOD::CHOLMOD UNKNOWN IMPORTED)
  # The parent of suitesparse/, so sources include <suitesparse/cholmod.h>.
  get_filename_component(_cholmod_parent ${CHOLMOD_INCLUDE_DIR} DIRECTORY)
  set_target_properties(CHOLMOD::CHOLMOD PROPERTIES
    IMPORTED_LOCATION ${CHOLMOD_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${_cholmod_parent})
endif()
