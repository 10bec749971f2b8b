# rcnav_sim: world geometry, ray casting, robots, reactive controller, environments, protocols,
# datasets and their preprocessing. Uses rcnav_core (RNG, context, JSON, npy) and nothing else.
file(GLOB RCNAV_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(rcnav_sim STATIC ${RCNAV_SIM_SOURCES})
target_include_directories(rcnav_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rcnav_sim PUBLIC rcnav_core)
# where the bundled environment files live (the program also accepts explicit paths)
target_compile_definitions(rcnav_sim PUBLIC RCNAV_ENV_DIR="${CMAKE_CURRENT_SOURCE_DIR}/environments")
