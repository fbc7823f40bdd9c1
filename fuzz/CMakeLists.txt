# Fuzz targets. With KNOTSTREAM_FUZZ_ENGINE=libfuzzer (the `fuzz` preset, clang) each target is a
# libFuzzer binary; otherwise it links replay_main.cpp and replays its seed and regression inputs
# as an ordinary ctest test.
set(KNOTSTREAM_FUZZ_ENGINE "replay" CACHE STRING "libfuzzer or replay")

# knotstream_add_fuzzer(<name> SOURCES ... LIBS ... INPUTS <dirs or files>...)
function(knotstream_add_fuzzer name)
  cmake_parse_arguments(arg "" "" "SOURCES;LIBS;INPUTS" ${ARGN})
  add_executable(${name} ${arg_SOURCES})
  knotstream_target_defaults(${name})
  target_link_libraries(${name} PRIVATE ${arg_LIBS})
  if(KNOTSTREAM_FUZZ_ENGINE STREQUAL "libfuzzer")
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  else()
    target_sources(${name} PRIVATE ${PROJECT_SOURCE_DIR}/fuzz/replay_main.cpp)
    if(KNOTSTREAM_BUILD_TESTS)
      add_test(NAME fuzz_replay.${name} COMMAND ${name} ${arg_INPUTS})
    endif()
  endif()
endfunction()

foreach(_dir formats codec protocol drivers)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${_dir}/CMakeLists.txt" AND NOT _dir IN_LIST KNOTSTREAM_SKIP_MODULES)
    add_subdirectory(${_dir})
  endif()
endforeach()
