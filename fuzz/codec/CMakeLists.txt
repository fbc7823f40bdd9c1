knotstream_add_fuzzer(codec_decoder_fuzzer
  SOURCES decoder_fuzzer.cpp
  LIBS knotstream::codec
  REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/regressions
  INPUTS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
