# One Google Benchmark binary per bench/*_bench.cc.
find_package(benchmark REQUIRED)
file(GLOB benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(src ${benches})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE rcnav::engine rcnav::sim benchmark::benchmark PkgConfig::OPENBLAS)
endforeach()

# workload_bench on a tiny shape (every stage printed) and on bad flags (the flag named)
if(RCNAV_BUILD_TESTS)
  foreach(mode tiny bad_flags)
    add_test(NAME workload_bench_${mode}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workload_bench_test.sh $<TARGET_FILE:workload_bench> ${mode})
    set_tests_properties(workload_bench_${mode} PROPERTIES TIMEOUT 60)
  endforeach()
endif()
