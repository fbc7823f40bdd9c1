knotstream_add_bench(bench_formats SOURCES formats_bench.cpp LIBS knotstream::formats)
