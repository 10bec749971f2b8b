# One Google Benchmark binary per bench/*_bench.cc.
find_package(benchmark REQUIRED)
file(GLOB benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(src ${benches})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE rcnav::engine rcnav::sim benchmark::benchmark PkgConfig::OPENBLAS)
endforeach()
