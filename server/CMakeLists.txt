# rcnav_server: the HTTP job service (REST API, durable jobs in SQLite, static web page).
file(GLOB RCNAV_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(rcnav_server STATIC ${RCNAV_SERVER_SOURCES})
add_library(rcnav::server ALIAS rcnav_server)
target_include_directories(rcnav_server PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(rcnav_server PUBLIC rcnav::exp rcnav::engine rcnav::sim PkgConfig::HTTPLIB SQLite::SQLite3 OpenSSL::Crypto Threads::Threads)

# The rcnav command-line program. Each subcommand lives in server/cli/cmd_*.cc and registers
# itself (the sources are compiled into the executable, so static registration is kept).
file(GLOB RCNAV_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
add_executable(rcnav ${RCNAV_CLI_SOURCES})
target_link_libraries(rcnav PRIVATE rcnav::server rcnav::exp rcnav::engine rcnav::sim)
if(RCNAV_MPI)
  target_link_libraries(rcnav PRIVATE MPI::MPI_CXX)
  target_compile_definitions(rcnav PRIVATE RCNAV_MPI)
endif()
# the web page `rcnav serve` serves by default: web/ in the build tree, the installed copy otherwise
target_compile_definitions(rcnav PRIVATE RCNAV_WEB_DIR="${PROJECT_SOURCE_DIR}/web"
  RCNAV_WEB_INSTALL_DIR="${CMAKE_INSTALL_PREFIX}/${RCNAV_INSTALL_DATADIR}/web")
