knotstream_add_fuzzer(protocol_stream_decoder_fuzzer
  SOURCES stream_decoder_fuzzer.cpp
  LIBS knotstream::protocol
  REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/stream
  INPUTS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/stream)
knotstream_add_fuzzer(protocol_recording_reader_fuzzer
  SOURCES recording_reader_fuzzer.cpp
  LIBS knotstream::protocol
  REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/recording
  INPUTS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/recording)
# The seed generator (run by hand when record types change): make_corpus fuzz/protocol/corpus
add_executable(protocol_make_corpus EXCLUDE_FROM_ALL make_corpus.cpp)
target_link_libraries(protocol_make_corpus PRIVATE knotstream::protocol)
knotstream_target_defaults(protocol_make_corpus)
