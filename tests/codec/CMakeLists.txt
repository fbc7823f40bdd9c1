knotstream_add_test(codec_tests
  SOURCES descriptor_test.cpp offline_test.cpp stream_test.cpp
  LIBS knotstream::codec)
if(TARGET knotstream_formats)
  knotstream_add_test(codec_corpus_tests SOURCES corpus_test.cpp LIBS knotstream::codec knotstream::formats)
endif()
