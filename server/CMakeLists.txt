# The rcnav command-line program. Each subcommand lives in server/cli/cmd_*.cc and registers
# itself (the sources are compiled into the executable, so static registration is kept).
file(GLOB RCNAV_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
add_executable(rcnav ${RCNAV_CLI_SOURCES})
target_link_libraries(rcnav PRIVATE rcnav_exp rcnav_engine rcnav_sim)
