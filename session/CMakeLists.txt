# knotstream::session — the session pipeline: frames and source events in, numbered, encoded
# protocol records out (the codec per marker inside). Pure: no sockets, threads, clocks, files or
# logging. knotstreamd serves its records; `knotstream compress` writes them to a file.
add_library(knotstream_session
  src/session_pipeline.cpp
  src/compress_to_recording.cpp
)
add_library(knotstream::session ALIAS knotstream_session)
target_include_directories(knotstream_session PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(knotstream_session PUBLIC knotstream::core knotstream::codec knotstream::protocol)
knotstream_target_defaults(knotstream_session)
