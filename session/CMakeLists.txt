# knotstream::session — the session pipeline: frames and source events in, numbered, encoded
# protocol records out (the codec per marker inside), and its inverse, the sample decoder: records
# in, reconstructed frames out. Pure: no sockets, threads, clocks, files or logging. knotstreamd
# serves the pipeline's records, `knotstream compress` writes them to a file; subscribers and the
# replay of .ksr files decode them with the sample decoder.
add_library(knotstream_session
  src/sample_decoder.cpp
  src/session_pipeline.cpp
  src/compress_to_recording.cpp
  src/compression_ratio.cpp
  src/trial_records.cpp
  src/bound_check.cpp
)
add_library(knotstream::session ALIAS knotstream_session)
target_include_directories(knotstream_session PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(knotstream_session PROPERTIES EXPORT_NAME session)  # installed: knotstream::session
target_link_libraries(knotstream_session PUBLIC knotstream::core knotstream::codec knotstream::protocol)
knotstream_target_defaults(knotstream_session)
