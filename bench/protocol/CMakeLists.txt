knotstream_add_bench(protocol_bench SOURCES protocol_bench.cpp LIBS knotstream::protocol)
