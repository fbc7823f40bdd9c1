# libFuzzer targets for the C3D and TRC readers. Seeds: the real corpus and the hand-made broken
# inputs in regressions/ (see regressions/README.md). Under GCC each target replays them as a test.
knotstream_add_fuzzer(fuzz_c3d_reader
  SOURCES c3d_reader_fuzz.cpp
  LIBS knotstream::formats
  REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/c3d
  INPUTS ${KNOTSTREAM_CORPUS_DIR})
knotstream_add_fuzzer(fuzz_trc_reader
  SOURCES trc_reader_fuzz.cpp
  LIBS knotstream::formats
  REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/trc
  INPUTS ${KNOTSTREAM_CORPUS_DIR}/SprintMotion.trc)
