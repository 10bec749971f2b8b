# The third-party packages rcnav's libraries link to, found by the build (CMakeLists.txt) and again
# by an installed package's rcnavConfig.cmake, so that both define the same imported targets:
# Threads, Eigen3, nlohmann_json, zlib, SQLite3, OpenSSL (its crypto library: SHA-256 of uploaded
# datasets), OpenBLAS and cpp-httplib (pkg-config), and the
# two libraries the static rcnav_engine links privately (CHOLMOD, LAPACKE) as rcnav_dep::cholmod
# and rcnav_dep::lapacke. Inside rcnavConfig.cmake a missing package makes find_package(rcnav) fail
# with its name (find_dependency); in the build it is an error.
include(CMakeFindDependencyMacro)
find_dependency(Threads)
find_dependency(Eigen3 3.4 NO_MODULE)
find_dependency(nlohmann_json 3.10)
find_dependency(ZLIB)
find_dependency(SQLite3)
find_dependency(OpenSSL)
find_dependency(PkgConfig)

# a pkg-config module as the imported target PkgConfig::<prefix> (kept if the caller made it)
macro(rcnav_pkg_dependency prefix module)
  if(NOT TARGET PkgConfig::${prefix})
    pkg_check_modules(${prefix} QUIET IMPORTED_TARGET ${module})
    if(NOT ${prefix}_FOUND)
      set(${CMAKE_FIND_PACKAGE_NAME}_NOT_FOUND_MESSAGE "pkg-config module ${module} not found")
      set(${CMAKE_FIND_PACKAGE_NAME}_FOUND FALSE)
      return()
    endif()
  endif()
endmacro()
rcnav_pkg_dependency(OPENBLAS openblas)
rcnav_pkg_dependency(HTTPLIB cpp-httplib)

# a library without a CMake or pkg-config file as the imported target rcnav_dep::<name>
macro(rcnav_library_dependency name)
  if(NOT TARGET rcnav_dep::${name})
    find_library(RCNAV_${name}_LIBRARY ${name})
    if(NOT RCNAV_${name}_LIBRARY)
      set(${CMAKE_FIND_PACKAGE_NAME}_NOT_FOUND_MESSAGE "library ${name} not found")
      set(${CMAKE_FIND_PACKAGE_NAME}_FOUND FALSE)
      return()
    endif()
    add_library(rcnav_dep::${name} UNKNOWN IMPORTED)
    set_target_properties(rcnav_dep::${name} PROPERTIES IMPORTED_LOCATION ${RCNAV_${name}_LIBRARY})
  endif()
endmacro()
rcnav_library_dependency(cholmod)
rcnav_library_dependency(lapacke)
