knotstream_add_bench(packets_bench
  SOURCES packets_bench.cpp
  LIBS knotstream::packets knotstream::formats)
target_compile_definitions(packets_bench PRIVATE
  KNOTSTREAM_BUNDLED_RECORDING="${PROJECT_SOURCE_DIR}/sim/data/Capture0002.c3d")
