# libFuzzer targets for the C3D, TRC and CSV readers. Seeds: the real corpus and the hand-made broken
# inputs in regressions/ (see regressions/README.md). Under GCC each target replays them as a test.
# The c3d.org files that take the reader's tolerant paths (an empty parameter section, a bad one,
# processor byte 0, POINT:USED against the header) seed it too.
set(_c3d_org ${KNOTSTREAM_CORPUS_DIR}/../c3d-org)
knotstream_add_fuzzer(fuzz_c3d_reader
  SOURCES c3d_reader_fuzz.cpp
  LIBS knotstream::formats
  REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/c3d
  INPUTS ${KNOTSTREAM_CORPUS_DIR}
         ${_c3d_org}/sample_20__phasespace_sample.c3d
         ${_c3d_org}/sample_18__bad_parameter_section.c3d
         ${_c3d_org}/examples__simple.c3d
         ${_c3d_org}/sample_27__kyowadengyo.c3d)
knotstream_add_fuzzer(fuzz_trc_reader
  SOURCES trc_reader_fuzz.cpp
  LIBS knotstream::formats
  REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/trc
  INPUTS ${KNOTSTREAM_CORPUS_DIR}/SprintMotion.trc)
knotstream_add_fuzzer(fuzz_csv_reader
  SOURCES csv_reader_fuzz.cpp
  LIBS knotstream::formats
  REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/csv
  INPUTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/csv)
