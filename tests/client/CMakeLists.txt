# One translation unit per public header (each compiles on its own).
file(GLOB _ks_client_headers RELATIVE ${PROJECT_SOURCE_DIR}/client/include
     ${PROJECT_SOURCE_DIR}/client/include/knotstream/client/*.hpp)
set(_ks_client_header_tus "")
foreach(_h IN LISTS _ks_client_headers)
  string(MAKE_C_IDENTIFIER "${_h}" _id)
  set(_tu ${CMAKE_CURRENT_BINARY_DIR}/header_check/${_id}.cpp)
  file(CONFIGURE OUTPUT ${_tu} CONTENT "#include \"${_h}\"\n")
  list(APPEND _ks_client_header_tus ${_tu})
endforeach()

knotstream_add_test(client_tests
  SOURCES connection_test.cpp recording_file_test.cpp ${_ks_client_header_tus}
  LIBS knotstream::client)

# A real session through a recording file on disk and back to frames: the client's file, the
# session's sample decoder, the codec and the bundled recording.
knotstream_add_test(client_session_tests
  SOURCES real_session_test.cpp
  LIBS knotstream::client knotstream::session knotstream::codec knotstream::formats)
