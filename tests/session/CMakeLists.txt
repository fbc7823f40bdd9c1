knotstream_add_test(session_tests
  SOURCES sample_decoder_test.cpp session_pipeline_test.cpp
  LIBS knotstream::session knotstream::formats knotstream::codec knotstream::protocol)
