# Eigen: only the independent dense solve the greedy is checked against (reference_greedy.hpp,
# included by offline_test.cpp and corpus_test.cpp).
knotstream_add_test(codec_tests
  SOURCES descriptor_test.cpp format_internals_test.cpp golden_test.cpp natural_codec_test.cpp offline_test.cpp
          stream_test.cpp
  LIBS knotstream::codec knotstream::codec_reference Eigen3::Eigen)
# golden_test.cpp reads (and, asked to, rewrites) the golden vectors in the source tree.
target_compile_definitions(codec_tests PRIVATE KNOTSTREAM_CODEC_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden")
# format_internals_test.cpp reaches the grammar's private header.
target_include_directories(codec_tests PRIVATE ${PROJECT_SOURCE_DIR}/codec/src)
knotstream_add_test(codec_corpus_tests
  SOURCES corpus_test.cpp batch_test.cpp run_sampler_test.cpp
  LIBS knotstream::codec knotstream::codec_reference knotstream::formats Eigen3::Eigen
  PROPERTIES TIMEOUT 1200)
