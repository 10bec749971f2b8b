# Fuzz entry points (LLVMFuzzerTestOneInput) of the request-body, config and dataset-file readers.
#   RCNAV_FUZZ=ON (clang): fuzz_job_request, fuzz_configs and fuzz_table, libFuzzer programs
#     (scripts/fuzz.sh)
#   otherwise, with the tests: fuzz_<target>_replay, the same entry
#     points with replay_main.cc, and the ctest fuzz_corpus_replay that runs them over
#     corpus/<target>/, so the corpus (and every finding added to it) is a regression suite of
#     the normal build too.
set(RCNAV_FUZZ_TARGETS fuzz_job_request fuzz_configs fuzz_table)
set(_fuzz_libs_fuzz_job_request rcnav::server rcnav::exp rcnav::engine rcnav::sim)
set(_fuzz_libs_fuzz_configs rcnav::exp rcnav::engine rcnav::sim)
set(_fuzz_libs_fuzz_table rcnav::data)

foreach(t IN LISTS RCNAV_FUZZ_TARGETS)
  if(RCNAV_FUZZ)
    set(exe ${t})
    add_executable(${exe} ${t}.cc)
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(exe ${t}_replay)
    add_executable(${exe} ${t}.cc replay_main.cc)
  endif()
  target_link_libraries(${exe} PRIVATE ${_fuzz_libs_${t}})
  target_include_directories(${exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endforeach()

# every corpus file through its entry point: the replay programs, or the libFuzzer programs with
# -runs=0 (execute the inputs once, no fuzzing); the finding-*.json inputs are the regressions.
set(_replay_cmd "")
foreach(t IN LISTS RCNAV_FUZZ_TARGETS)
  if(RCNAV_FUZZ)
    list(APPEND _replay_cmd "$<TARGET_FILE:${t}> -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}")
  else()
    list(APPEND _replay_cmd "$<TARGET_FILE:${t}_replay> ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}")
  endif()
endforeach()
list(JOIN _replay_cmd " && " _replay_cmd)
add_test(NAME fuzz_corpus_replay COMMAND sh -c "${_replay_cmd}")
set_tests_properties(fuzz_corpus_replay PROPERTIES TIMEOUT 300)
