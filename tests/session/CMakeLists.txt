# One translation unit per public header, compiled into the test binary: every public header
# compiles on its own (STYLE.md).
file(GLOB _ks_session_headers RELATIVE ${PROJECT_SOURCE_DIR}/session/include
     ${PROJECT_SOURCE_DIR}/session/include/knotstream/session/*.hpp)
set(_ks_session_header_tus "")
foreach(_h IN LISTS _ks_session_headers)
  string(MAKE_C_IDENTIFIER "${_h}" _id)
  set(_tu ${CMAKE_CURRENT_BINARY_DIR}/header_check/${_id}.cpp)
  file(CONFIGURE OUTPUT ${_tu} CONTENT "#include \"${_h}\"\n")
  list(APPEND _ks_session_header_tus ${_tu})
endforeach()

knotstream_add_test(session_tests
  SOURCES compression_ratio_test.cpp sample_decoder_test.cpp session_pipeline_test.cpp trial_test.cpp worst_case_test.cpp
          ${_ks_session_header_tus}
  LIBS knotstream::session knotstream::formats knotstream::codec knotstream::protocol)
