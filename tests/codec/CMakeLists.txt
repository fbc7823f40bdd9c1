# Eigen: only the independent dense solve the greedy is checked against (reference_greedy.hpp,
# included by offline_test.cpp and corpus_test.cpp).
knotstream_add_test(codec_tests
  SOURCES descriptor_test.cpp format_internals_test.cpp natural_codec_test.cpp offline_test.cpp stream_test.cpp
  LIBS knotstream::codec knotstream::codec_reference Eigen3::Eigen)
# format_internals_test.cpp reaches the grammar's private header.
target_include_directories(codec_tests PRIVATE ${PROJECT_SOURCE_DIR}/codec/src)
knotstream_add_test(codec_corpus_tests
  SOURCES corpus_test.cpp batch_test.cpp run_sampler_test.cpp
  LIBS knotstream::codec knotstream::codec_reference knotstream::formats Eigen3::Eigen
  PROPERTIES TIMEOUT 1200)
