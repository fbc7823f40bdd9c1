knotstream_add_bench(codec_bench SOURCES codec_bench.cpp
  LIBS knotstream::codec knotstream::codec_reference knotstream::formats)
# Not a Google Benchmark: byte hashes and single passes for callgrind (docs/resampling.md).
add_executable(codec_count codec_count.cpp)
knotstream_target_defaults(codec_count)
target_link_libraries(codec_count PRIVATE knotstream::codec knotstream::codec_reference knotstream::formats)
target_compile_definitions(codec_count PRIVATE KNOTSTREAM_DEFAULT_CORPUS_DIR="${KNOTSTREAM_CORPUS_DIR}")
