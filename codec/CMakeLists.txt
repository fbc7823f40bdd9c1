# knotstream::codec — the streaming, error-bounded cubic Hermite codec: encoder, decoder (of
# every spline kind, the offline ones included), descriptors and the run sampler. What the daemon,
# the session pipeline and every subscriber link. Pure: no files, threads, clocks or logging.
add_library(knotstream_codec
  src/descriptor.cpp
  src/run_sampler.cpp
  src/knot_decoder.cpp
  src/stream_encoder.cpp
)
add_library(knotstream::codec ALIAS knotstream_codec)
target_include_directories(knotstream_codec PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(knotstream_codec PUBLIC knotstream::core)
set_target_properties(knotstream_codec PROPERTIES EXPORT_NAME codec)  # installed: knotstream::codec
knotstream_target_defaults(knotstream_codec)

# knotstream::codec_reference — whole recordings only, for `knotstream compress/decode/report/plot`,
# the benchmarks and the tests: the seed paper's offline greedy and the sync baseline (the
# natural-cubic file formats, coded with the decoder's own format header, src/natural_format.hpp),
# and compress_trajectory / decompress_stream / compare over a whole trajectory in every mode.
# Pure, like the codec.
add_library(knotstream_codec_reference
  reference/src/compress.cpp
  reference/src/natural_encoder.cpp
  reference/src/offline.cpp
)
add_library(knotstream::codec_reference ALIAS knotstream_codec_reference)
target_include_directories(knotstream_codec_reference
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/reference/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(knotstream_codec_reference PUBLIC knotstream::codec knotstream::core)
knotstream_target_defaults(knotstream_codec_reference)
