# One translation unit per public header, compiled into the test binary: every public header
# compiles on its own (STYLE.md).
file(GLOB _ks_protocol_headers RELATIVE ${PROJECT_SOURCE_DIR}/protocol/include
     ${PROJECT_SOURCE_DIR}/protocol/include/knotstream/protocol/*.hpp)
set(_ks_header_tus "")
foreach(_h IN LISTS _ks_protocol_headers)
  string(MAKE_C_IDENTIFIER "${_h}" _id)
  set(_tu ${CMAKE_CURRENT_BINARY_DIR}/header_check/${_id}.cpp)
  file(CONFIGURE OUTPUT ${_tu} CONTENT "#include \"${_h}\"\n")
  list(APPEND _ks_header_tus ${_tu})
endforeach()

knotstream_add_test(protocol_tests
  SOURCES analog_records_test.cpp compact_wire_test.cpp crc32c_test.cpp decoder_test.cpp golden_test.cpp golden_v2_test.cpp recording_test.cpp roundtrip_test.cpp
          fuzz_seed_test.cpp step_state_test.cpp
          ${_ks_header_tus}
  LIBS knotstream::protocol)
target_compile_definitions(protocol_tests PRIVATE KNOTSTREAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Version 2 on the corpus: the session pipeline's records of real recordings, through a version 2
# file and version 2 wire records, decoded by the codec (links what protocol_tests must not).
knotstream_add_test(protocol_corpus_tests
  SOURCES corpus_v2_test.cpp
  LIBS knotstream::protocol knotstream::session knotstream::formats knotstream::codec)
