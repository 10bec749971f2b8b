# Install rules and the exported CMake package. `cmake --install build --prefix P` puts
#   P/lib/librcnav_*.a,
#   P/include/rcnav/{core,data,esn,sim,exp,server}/*.h, P/bin/rcnav,
#   P/share/rcnav/{environments,experiments,web} (the bundled data, see rcnav/core/data_dir.h),
#   P/lib/cmake/rcnav/ (rcnavConfig.cmake, its version file and rcnavTargets.cmake),
# so that a project outside the tree uses `find_package(rcnav)` and links rcnav::core,
# rcnav::data, rcnav::engine, rcnav::sim, rcnav::exp or rcnav::server (tests/consumer/ is such a project).
include(CMakePackageConfigHelpers)
set(RCNAV_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/rcnav)

# the libraries: every rcnav_* library target of the component folders (so that a new library
# in one of them is installed and exported without listing it here), exported as rcnav::<name
# without the rcnav_ prefix>, the aliases the build tree uses
get_property(_rcnav_dirs DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTY SUBDIRECTORIES)
set(RCNAV_LIBRARIES "")
foreach(dir ${_rcnav_dirs})
  if(dir MATCHES "/(tests|bench)$")
    continue()
  endif()
  get_property(_targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t ${_targets})
    get_target_property(_type ${t} TYPE)
    if(_type MATCHES "^(STATIC|OBJECT)_LIBRARY$" AND t MATCHES "^rcnav_(.+)$")
      set_target_properties(${t} PROPERTIES EXPORT_NAME ${CMAKE_MATCH_1})
      list(APPEND RCNAV_LIBRARIES ${t})
    endif()
  endforeach()
endforeach()
# a consumer compiles rcnav's headers (Eigen types included) for the same ISA as the libraries:
# Eigen's alignment, and so its allocation ABI, depends on -march
if(RCNAV_MARCH)
  target_compile_options(rcnav_core INTERFACE $<INSTALL_INTERFACE:-march=${RCNAV_MARCH}>)
endif()

# OBJECTS DESTINATION serves rcnav_exp while it is an OBJECT library; a STATIC one goes to ARCHIVE
install(TARGETS ${RCNAV_LIBRARIES}
  EXPORT rcnavTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  OBJECTS DESTINATION ${CMAKE_INSTALL_LIBDIR}/rcnav-objects
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS rcnav RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# the public headers: every <folder>/include/ of the component folders
foreach(dir ${_rcnav_dirs})
  if(IS_DIRECTORY ${dir}/include AND NOT dir MATCHES "/(tests|bench)$")
    install(DIRECTORY ${dir}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
  endif()
endforeach()

# the bundled data
install(DIRECTORY ${PROJECT_SOURCE_DIR}/simulator/environments/ DESTINATION ${RCNAV_INSTALL_DATADIR}/environments
        FILES_MATCHING PATTERN "*.json")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/experiments/ DESTINATION ${RCNAV_INSTALL_DATADIR}/experiments
        FILES_MATCHING PATTERN "*.json" PATTERN "include" EXCLUDE PATTERN "src" EXCLUDE)
install(FILES ${PROJECT_SOURCE_DIR}/web/index.html ${PROJECT_SOURCE_DIR}/web/app.js ${PROJECT_SOURCE_DIR}/web/style.css
        DESTINATION ${RCNAV_INSTALL_DATADIR}/web)
# the plotting library the page loads, when scripts/setup.sh has installed it
install(FILES ${PROJECT_SOURCE_DIR}/web/node_modules/plotly.js-dist-min/plotly.min.js OPTIONAL
        DESTINATION ${RCNAV_INSTALL_DATADIR}/web/node_modules/plotly.js-dist-min)

# the package
install(EXPORT rcnavTargets NAMESPACE rcnav:: DESTINATION ${RCNAV_INSTALL_CMAKEDIR})
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/rcnavConfig.cmake.in
  ${PROJECT_BINARY_DIR}/rcnavConfig.cmake INSTALL_DESTINATION ${RCNAV_INSTALL_CMAKEDIR}
  PATH_VARS RCNAV_INSTALL_DATADIR)
# 0.x: a minor version may break the API
write_basic_package_version_file(${PROJECT_BINARY_DIR}/rcnavConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/rcnavConfig.cmake ${PROJECT_BINARY_DIR}/rcnavConfigVersion.cmake
              ${CMAKE_CURRENT_LIST_DIR}/rcnavDependencies.cmake
        DESTINATION ${RCNAV_INSTALL_CMAKEDIR})
