# rcnav_exp: the paper's experiments as named, data-driven experiment kinds (the JSON presets
# live next to this file), their results documents and the reproduction report.
file(GLOB RCNAV_EXP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
# an OBJECT library, so that every kind's static registrar is linked into each consumer
add_library(rcnav_exp OBJECT ${RCNAV_EXP_SOURCES})
target_include_directories(rcnav_exp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rcnav_exp PUBLIC rcnav_engine rcnav_sim)
target_compile_definitions(rcnav_exp PUBLIC RCNAV_EXPERIMENTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
