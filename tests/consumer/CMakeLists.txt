# A project outside rcnav's tree that uses an installed rcnav through its CMake package; the
# package_consumer test (tests/package_consumer.sh) installs the build into a temporary prefix,
# configures this folder with CMAKE_PREFIX_PATH=<prefix>, builds it and runs the program.
cmake_minimum_required(VERSION 3.25)
project(rcnav_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(rcnav 0.1 REQUIRED)
add_executable(rcnav_consumer main.cc)
# rcnav::server is linked only to check that its exported dependencies resolve
target_link_libraries(rcnav_consumer PRIVATE rcnav::exp rcnav::engine rcnav::sim rcnav::server)
