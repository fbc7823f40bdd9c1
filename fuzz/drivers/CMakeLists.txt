knotstream_add_fuzzer(packet_decoder_fuzz
  SOURCES packet_decoder_fuzz.cpp
  LIBS knotstream::packets
  INPUTS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
