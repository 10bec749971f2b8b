cmake_minimum_required(VERSION 3.25)
project(rcnav VERSION 0.1.0 LANGUAGES C CXX)

# ---- options ---------------------------------------------------------------------------------
set(RCNAV_MARCH "native" CACHE STRING "value of -march (empty: compiler default)")
option(RCNAV_BUILD_TESTS "build the GoogleTest suites" ON)
option(RCNAV_BUILD_BENCH "build the Google Benchmark suites" ON)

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
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

# ---- dependencies (all Debian packages, see scripts/setup.sh) --------------------------------
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
find_path(SPECTRA_INCLUDE_DIR Spectra/GenEigsSolver.h REQUIRED)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(LAPACKE_LIBRARY lapacke REQUIRED)
find_package(ZLIB REQUIRED)

# ---- components ------------------------------------------------------------------------------
add_subdirectory(engine)      # rcnav_core, rcnav_engine (never depends on the others)
add_subdirectory(simulator)   # rcnav_sim (uses rcnav_core only)
add_subdirectory(experiments) # rcnav_exp (uses the engine and the simulator)
add_subdirectory(server)      # the rcnav program (uses the experiments)

if(RCNAV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RCNAV_BUILD_BENCH)
  add_subdirectory(bench)
endif()
