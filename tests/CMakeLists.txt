# One test binary per component folder; tests mirror the source tree (one *_test.cc per unit).
find_package(GTest REQUIRED)
include(GoogleTest)

function(rcnav_test_dir name dir)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
  if(srcs)
    add_executable(${name} ${srcs})
    target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${name} PRIVATE RCNAV_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/${dir}/data")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endfunction()

rcnav_test_dir(core_tests core rcnav_core)
rcnav_test_dir(engine_tests engine rcnav_engine)
rcnav_test_dir(simulator_tests simulator rcnav_sim)
rcnav_test_dir(experiments_tests experiments rcnav_exp rcnav_engine rcnav_sim)
rcnav_test_dir(server_tests server rcnav_server rcnav_exp rcnav_engine rcnav_sim)

# The job service end to end: curl against the real binary (tests/smoke.sh) and the web page in
# headless Chromium (web/test/, node's test runner + playwright-core; scripts/setup.sh installs both).
add_test(NAME server_smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/smoke.sh $<TARGET_FILE:rcnav>)
set_tests_properties(server_smoke PROPERTIES TIMEOUT 180)
find_program(RCNAV_NODE node REQUIRED)
add_test(NAME web_browser COMMAND ${RCNAV_NODE} --test ${PROJECT_SOURCE_DIR}/web/test/)
set_tests_properties(web_browser PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE ENVIRONMENT "RCNAV_BIN=$<TARGET_FILE:rcnav>")
