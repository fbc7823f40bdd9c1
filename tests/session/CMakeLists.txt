knotstream_add_test(session_tests
  SOURCES session_pipeline_test.cpp
  LIBS knotstream::session knotstream::formats knotstream::codec knotstream::protocol)
