# Google Benchmark programs, one per module. Timing goals live here, never in unit tests.
# knotstream_add_bench(<name> SOURCES ... LIBS ...)
function(knotstream_add_bench name)
  cmake_parse_arguments(arg "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${arg_SOURCES})
  knotstream_target_defaults(${name})
  target_link_libraries(${name} PRIVATE ${arg_LIBS} benchmark::benchmark benchmark::benchmark_main)
  target_compile_definitions(${name} PRIVATE KNOTSTREAM_DEFAULT_CORPUS_DIR="${KNOTSTREAM_CORPUS_DIR}")
endfunction()

foreach(_dir formats codec protocol drivers e2e)
  add_subdirectory(${_dir})
endforeach()
