knotstream_add_bench(packets_bench
  SOURCES packets_bench.cpp
  LIBS knotstream::packets knotstream::formats)
target_compile_definitions(packets_bench PRIVATE
  KNOTSTREAM_BUNDLED_RECORDING="${PROJECT_SOURCE_DIR}/sim/data/Capture0002.c3d")
knotstream_add_bench(replay_bench
  SOURCES replay_bench.cpp
  LIBS knotstream::drivers knotstream::session knotstream::formats knotstream::protocol)
target_compile_definitions(replay_bench PRIVATE
  KNOTSTREAM_BUNDLED_RECORDING="${PROJECT_SOURCE_DIR}/sim/data/Capture0002.c3d")
