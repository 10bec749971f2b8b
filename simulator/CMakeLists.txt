# rcnav_sim: world geometry, ray casting, robots, reactive controller, environments, protocols,
# the batched simulation. Records into the dataset layer (rcnav_data, engine/) and uses rcnav_core.
file(GLOB RCNAV_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(rcnav_sim STATIC ${RCNAV_SIM_SOURCES})
add_library(rcnav::sim ALIAS rcnav_sim)
target_include_directories(rcnav_sim PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(rcnav_sim PUBLIC rcnav::data rcnav::core)
# where the bundled environment files live (the program also accepts explicit paths): this
# folder in the build tree, the installed copy otherwise (rcnav/core/data_dir.h; an installed
# package's rcnavConfig.cmake gives its consumers the installed folder)
target_compile_definitions(rcnav_sim PUBLIC $<BUILD_INTERFACE:RCNAV_ENV_DIR="${CMAKE_CURRENT_SOURCE_DIR}/environments">
  PRIVATE RCNAV_ENV_INSTALL_DIR="${CMAKE_INSTALL_PREFIX}/${RCNAV_INSTALL_DATADIR}/environments")
