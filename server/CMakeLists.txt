# rcnav_server: the HTTP job service (REST API, durable jobs in SQLite, static web page).
find_package(SQLite3 REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
file(GLOB RCNAV_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(rcnav_server STATIC ${RCNAV_SERVER_SOURCES})
target_include_directories(rcnav_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rcnav_server PUBLIC rcnav_exp rcnav_engine rcnav_sim PkgConfig::HTTPLIB SQLite::SQLite3 Threads::Threads)

# The rcnav command-line program. Each subcommand lives in server/cli/cmd_*.cc and registers
# itself (the sources are compiled into the executable, so static registration is kept).
file(GLOB RCNAV_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
add_executable(rcnav ${RCNAV_CLI_SOURCES})
target_link_libraries(rcnav PRIVATE rcnav_server rcnav_exp rcnav_engine rcnav_sim)
target_compile_definitions(rcnav PRIVATE RCNAV_WEB_DIR="${PROJECT_SOURCE_DIR}/web")
