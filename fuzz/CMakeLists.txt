# Fuzz targets. With KNOTSTREAM_FUZZ_ENGINE=libfuzzer (the `fuzz` preset, clang) each target is a
# libFuzzer binary, and a ctest test `fuzz_run.<target>` fuzzes it for KNOTSTREAM_FUZZ_SECONDS
# (run_fuzzer.sh; a crash lands in the target's regression folder). Otherwise it links
# replay_main.cpp and replays its seed and regression inputs as an ordinary ctest test.
set(KNOTSTREAM_FUZZ_ENGINE "replay" CACHE STRING "libfuzzer or replay")
set(KNOTSTREAM_FUZZ_SECONDS 45 CACHE STRING "seconds each libFuzzer target runs as a ctest test")

if(KNOTSTREAM_FUZZ_ENGINE STREQUAL "libfuzzer")
  # The fuzz preset builds only these (and what they link), and runs them from this folder:
  #   ctest --test-dir build/fuzz/fuzz -L fuzz
  enable_testing()
  add_custom_target(fuzzers)
endif()

# knotstream_add_fuzzer(<name> SOURCES ... LIBS ... REGRESSIONS <dir> INPUTS <dirs or files>...)
# REGRESSIONS: where crashes found by the fuzzer are kept (replayed with the INPUTS).
function(knotstream_add_fuzzer name)
  cmake_parse_arguments(arg "" "REGRESSIONS" "SOURCES;LIBS;INPUTS" ${ARGN})
  if(NOT arg_REGRESSIONS)
    set(arg_REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/regressions)
  endif()
  add_executable(${name} ${arg_SOURCES})
  knotstream_target_defaults(${name})
  target_link_libraries(${name} PRIVATE ${arg_LIBS})
  if(KNOTSTREAM_FUZZ_ENGINE STREQUAL "libfuzzer")
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzzers ${name})
    add_test(NAME fuzz_run.${name}
             COMMAND ${PROJECT_SOURCE_DIR}/fuzz/run_fuzzer.sh $<TARGET_FILE:${name}> ${KNOTSTREAM_FUZZ_SECONDS}
                     ${arg_REGRESSIONS} ${CMAKE_CURRENT_BINARY_DIR}/${name}.corpus ${arg_INPUTS})
    math(EXPR _timeout "${KNOTSTREAM_FUZZ_SECONDS} + 240")
    set_tests_properties(fuzz_run.${name} PROPERTIES TIMEOUT ${_timeout} LABELS fuzz)
  else()
    target_sources(${name} PRIVATE ${PROJECT_SOURCE_DIR}/fuzz/replay_main.cpp)
    if(KNOTSTREAM_BUILD_TESTS)
      add_test(NAME fuzz_replay.${name} COMMAND ${name} ${arg_INPUTS} ${arg_REGRESSIONS})
    endif()
  endif()
endfunction()

foreach(_dir formats codec protocol drivers)
  add_subdirectory(${_dir})
endforeach()
