knotstream_add_fuzzer(packet_decoder_fuzz
  SOURCES packet_decoder_fuzz.cpp
  LIBS knotstream::packets
  REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/packet_decoder
  INPUTS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
# The replay source's reading of knotstream recordings. Seeds: a real session (the bundled
# recording, 4 markers with a gap, made by the session pipeline) and the protocol's recording
# seeds (sessions, corrupt and truncated files).
knotstream_add_fuzzer(replay_recording_fuzz
  SOURCES replay_recording_fuzz.cpp
  LIBS knotstream::drivers
  REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/replay_recording
  INPUTS ${CMAKE_CURRENT_SOURCE_DIR}/corpus_ksr ${PROJECT_SOURCE_DIR}/fuzz/protocol/corpus/recording)
