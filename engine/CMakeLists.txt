# rcnav_core: execution context, counter-based RNG, errors, strict JSON reading, .npy/.npz I/O.
# rcnav_engine: reservoirs, batched runs, readout training, metrics, model files.
file(GLOB RCNAV_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.cc)
add_library(rcnav_core STATIC ${RCNAV_CORE_SOURCES})
add_library(rcnav::core ALIAS rcnav_core)
target_include_directories(rcnav_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(rcnav_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
                                 PRIVATE PkgConfig::OPENBLAS ZLIB::ZLIB)
target_compile_definitions(rcnav_core PUBLIC RCNAV_VERSION="${PROJECT_VERSION}")

file(GLOB RCNAV_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/esn/*.cc)
add_library(rcnav_engine STATIC ${RCNAV_ENGINE_SOURCES})
add_library(rcnav::engine ALIAS rcnav_engine)
target_include_directories(rcnav_engine PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                        PRIVATE ${SPECTRA_INCLUDE_DIR} ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(rcnav_engine PUBLIC rcnav::core PkgConfig::OPENBLAS
                                   PRIVATE rcnav_dep::cholmod rcnav_dep::lapacke)
# vmath's normal generator needs sqrt without errno handling to vectorise (its argument is >= 0)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/esn/vmath.cc PROPERTIES COMPILE_OPTIONS -fno-math-errno)
