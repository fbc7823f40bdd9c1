# knotstream::codec — the resampler: the paper's offline greedy (reference) and the streaming,
# error-bounded cubic Hermite codec. Pure: no files, threads, clocks or logging.
add_library(knotstream_codec
  src/compress.cpp
  src/descriptor.cpp
  src/natural_encoder.cpp
  src/offline.cpp
  src/run_sampler.cpp
  src/stream_decoder.cpp
  src/stream_encoder.cpp
)
add_library(knotstream::codec ALIAS knotstream_codec)
target_include_directories(knotstream_codec PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(knotstream_codec PUBLIC knotstream::core)
knotstream_target_defaults(knotstream_codec)
