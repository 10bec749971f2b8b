cmake_minimum_required(VERSION 3.25)
project(rcnav VERSION 0.1.0 LANGUAGES C CXX)

# ---- options ---------------------------------------------------------------------------------
set(RCNAV_MARCH "native" CACHE STRING "value of -march (empty: compiler default)")
option(RCNAV_BUILD_TESTS "build the GoogleTest suites" ON)
option(RCNAV_BUILD_BENCH "build the Google Benchmark suites" ON)
set(RCNAV_SANITIZE "" CACHE STRING "sanitizers for every target, e.g. \"address;undefined\" (empty: none)")
option(RCNAV_FUZZ "build the libFuzzer targets of tests/fuzz (clang only; scripts/fuzz.sh)" OFF)
option(RCNAV_PYTHON "build the Python package's engine module (python/, pybind11)" ON)
# MPI runs of `rcnav sweep` and `rcnav reproduce` (docs/scaling.md): on when Open MPI is found,
# off in sanitizer and fuzz builds (Open MPI's own allocations would be reported as leaks)
find_package(MPI QUIET COMPONENTS CXX)
if(MPI_CXX_FOUND AND NOT RCNAV_SANITIZE AND NOT RCNAV_FUZZ)
  set(_rcnav_mpi_default ON)
else()
  set(_rcnav_mpi_default OFF)
endif()
option(RCNAV_MPI "build rcnav with MPI (sweeps and reproductions over mpirun / srun ranks)" ${_rcnav_mpi_default})
if(RCNAV_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "RCNAV_MPI=ON but no MPI was found (scripts/setup.sh installs Open MPI)")
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
# strict ISO mode; -ffp-contract=off below: for C++ GCC contracts a*b+c into FMA by default even
# in ISO mode (only C turns it off), and contraction differs between vector and scalar loop code
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

add_compile_options(-Wall -Wextra -Wno-unused-parameter -ffp-contract=off)
# GCC 12 reports false "may be used uninitialized" warnings inside Eigen's AVX-512 packet code
add_compile_options($<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
if(RCNAV_MARCH)
  add_compile_options(-march=${RCNAV_MARCH})
endif()
# sanitizers: every finding ends the process (-fno-sanitize-recover), so a test run fails on it
if(RCNAV_SANITIZE)
  list(JOIN RCNAV_SANITIZE "," _rcnav_sanitizers)
  add_compile_options(-fsanitize=${_rcnav_sanitizers} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${_rcnav_sanitizers} -fno-sanitize-recover=all)
endif()
# libFuzzer: every unit carries the coverage instrumentation, the fuzz targets link the driver
# (tests/fuzz/CMakeLists.txt). Combine with RCNAV_SANITIZE="address;undefined".
if(RCNAV_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RCNAV_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

# ---- dependencies (all Debian packages, see scripts/setup.sh) --------------------------------
# the ones an installed package needs again are in cmake/rcnavDependencies.cmake; the rest are
# used only to build (header-only Spectra, CHOLMOD's headers)
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
set(CMAKE_FIND_PACKAGE_NAME rcnav)  # find_dependency() below reads rcnav_FIND_REQUIRED
set(rcnav_FIND_REQUIRED ON)
include(rcnavDependencies)
unset(CMAKE_FIND_PACKAGE_NAME)
if(DEFINED rcnav_FOUND AND NOT rcnav_FOUND)
  message(FATAL_ERROR "${rcnav_NOT_FOUND_MESSAGE} (scripts/setup.sh installs it)")
endif()
find_path(SPECTRA_INCLUDE_DIR Spectra/GenEigsSolver.h REQUIRED)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
include(GNUInstallDirs)
# where `cmake --install` puts the bundled data; the programs look there when the source tree's
# folders are absent (rcnav/core/data_dir.h)
set(RCNAV_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/rcnav)

# ---- components ------------------------------------------------------------------------------
add_subdirectory(engine)      # rcnav_core, rcnav_engine (never depends on the others)
add_subdirectory(simulator)   # rcnav_sim (uses rcnav_core only)
add_subdirectory(experiments) # rcnav_exp (uses the engine and the simulator)
add_subdirectory(server)      # the rcnav program (uses the experiments)
if(RCNAV_PYTHON AND NOT RCNAV_FUZZ AND NOT RCNAV_SANITIZE)
  add_subdirectory(python)    # rcnav._rcnav (uses the server's local jobs and the engine)
endif()

if(RCNAV_BUILD_TESTS OR RCNAV_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)  # the fuzz entry points (replayed over the corpus by ctest)
endif()
if(RCNAV_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(RCNAV_BUILD_BENCH)
  add_subdirectory(bench)
endif()

include(rcnavInstall)  # install rules and the exported CMake package (find_package(rcnav))
include(rcnavFormat)   # the format and format-check targets (when clang-format is found)
