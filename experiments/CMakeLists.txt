# rcnav_exp: the paper's experiments as named, data-driven experiment kinds (the JSON presets
# live next to this file), their results documents and the reproduction report.
file(GLOB RCNAV_EXP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
# a static library: the kinds are listed in one table (experiment.cc), no static registrars
add_library(rcnav_exp STATIC ${RCNAV_EXP_SOURCES})
add_library(rcnav::exp ALIAS rcnav_exp)
target_include_directories(rcnav_exp PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(rcnav_exp PUBLIC rcnav::engine rcnav::sim)
# the presets: this folder in the build tree, the installed copy otherwise (see simulator/)
target_compile_definitions(rcnav_exp PUBLIC $<BUILD_INTERFACE:RCNAV_EXPERIMENTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}">
  PRIVATE RCNAV_EXPERIMENTS_INSTALL_DIR="${CMAKE_INSTALL_PREFIX}/${RCNAV_INSTALL_DATADIR}/experiments")
