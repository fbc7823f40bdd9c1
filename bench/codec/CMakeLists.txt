if(TARGET knotstream_formats)
  knotstream_add_bench(codec_bench SOURCES codec_bench.cpp LIBS knotstream::codec knotstream::formats)
endif()
